//! Loads an FMI 2.0 Co-Simulation FMU and calls its C API: the master's FFI boundary.
//!
//! The .fmu is extracted into a folder, its `binaries/linux64/<modelIdentifier>.so` is loaded with
//! `dlopen` (libloading) and the functions the master needs are resolved once. Every `unsafe`
//! block calls a resolved FMI function with arguments that satisfy the FMI 2.0 contract.
//!
//! The archive is not trusted: only a regular file is opened; extraction refuses symbolic links,
//! special files, absolute or `..` paths and duplicate names, and stops at [`ExtractLimits`]
//! counting the bytes actually written (not the sizes the zip headers claim); the
//! modelIdentifier must be a C identifier (see [`super::description`]); and the library must
//! be a complete ELF shared object for this machine before `dlopen` maps it (see [`check_elf`]).

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use libloading::Library;

use super::description::{Description, DescriptionError};

/// FMI 2.0 status codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiStatus {
    /// fmi2OK.
    Ok,
    /// fmi2Warning.
    Warning,
    /// fmi2Discard.
    Discard,
    /// fmi2Error.
    Error,
    /// fmi2Fatal.
    Fatal,
    /// fmi2Pending or an unknown code.
    Other(c_int),
}

impl FmiStatus {
    fn from_c(code: c_int) -> Self {
        match code {
            0 => FmiStatus::Ok,
            1 => FmiStatus::Warning,
            2 => FmiStatus::Discard,
            3 => FmiStatus::Error,
            4 => FmiStatus::Fatal,
            c => FmiStatus::Other(c),
        }
    }

    /// OK or Warning.
    pub fn is_ok(self) -> bool {
        matches!(self, FmiStatus::Ok | FmiStatus::Warning)
    }
}

/// An FMU that cannot be loaded or a call that failed.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// File-system problem.
    #[error("{path}: {source}")]
    Io {
        /// Path concerned.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Not a zip archive.
    #[error("{path} is not a valid .fmu archive: {message}")]
    Archive {
        /// Path concerned.
        path: PathBuf,
        /// Cause.
        message: String,
    },
    /// Bad modelDescription.xml.
    #[error("{path}: {source}")]
    Description {
        /// Path concerned.
        path: PathBuf,
        /// Cause.
        source: DescriptionError,
    },
    /// The shared library or a symbol is missing.
    #[error("{path}: cannot load {what}: {message}")]
    Library {
        /// Library path.
        path: PathBuf,
        /// Which library or symbol.
        what: String,
        /// Cause.
        message: String,
    },
    /// An FMI call did not return OK.
    #[error("{instance}: {function} returned {status:?}{}", because(.reason))]
    Call {
        /// FmuInstance name.
        instance: String,
        /// Function name.
        function: &'static str,
        /// FmiStatus.
        status: FmiStatus,
        /// What the FMU logged with a non-OK status during the call (empty if nothing).
        reason: String,
    },
    /// fmi2Instantiate returned NULL.
    #[error("{instance}: fmi2Instantiate failed (NULL){}", because(.reason))]
    Instantiate {
        /// FmuInstance name.
        instance: String,
        /// What the FMU logged with a non-OK status during the call (empty if nothing).
        reason: String,
    },
    /// The path given as an FMU is not a regular file.
    #[error("{path} is {kind}, not a regular .fmu file")]
    NotAFile {
        /// Path concerned.
        path: PathBuf,
        /// What it is instead ("a directory", "a FIFO", ...).
        kind: &'static str,
    },
    /// A name with an interior NUL.
    #[error("string `{0}` contains a NUL byte")]
    Nul(String),
}

fn because(reason: &str) -> String {
    if reason.is_empty() {
        " (the FMU logged no reason)".into()
    } else {
        format!(": {reason}")
    }
}

/// Caps on what extracting one .fmu may write, checked against the bytes actually written.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ExtractLimits {
    /// Most entries (files and folders) in the archive.
    pub max_entries: usize,
    /// Most bytes one entry may expand to.
    pub max_entry_bytes: u64,
    /// Most bytes all entries together may expand to.
    pub max_total_bytes: u64,
}

impl Default for ExtractLimits {
    /// 10,000 entries, 512 MiB per entry, 1 GiB in all: far above any FMU we ship (one
    /// 14 MB library and its description), far below what fills a disk.
    fn default() -> Self {
        Self {
            max_entries: 10_000,
            max_entry_bytes: 512 << 20,
            max_total_bytes: 1 << 30,
        }
    }
}

type Component = *mut c_void;

/// What an instance logged with a non-OK status since the master's last FMI call began: the
/// reason attached to the error of a failing call. Bounded, so a chatty FMU cannot grow it.
#[derive(Debug, Default)]
struct CallLog {
    messages: Mutex<Vec<String>>,
    // Set by `push`: lets `clear`, called before every FMI call, skip the lock when empty.
    any: AtomicBool,
}

impl CallLog {
    const MAX_MESSAGES: usize = 8;
    const MAX_CHARS: usize = 2000;

    fn push(&self, message: &str) {
        let mut m = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        if m.len() < Self::MAX_MESSAGES {
            m.push(message.chars().take(Self::MAX_CHARS).collect());
        }
        self.any.store(true, Ordering::Release);
    }

    fn clear(&self) {
        if self.any.swap(false, Ordering::Acquire) {
            self.messages
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .clear();
        }
    }

    fn take(&self) -> String {
        let mut m = self.messages.lock().unwrap_or_else(|e| e.into_inner());
        let text = m.join("; ");
        m.clear();
        self.any.store(false, Ordering::Release);
        text
    }
}
// The logger is variadic in C. The master declares it with one explicit argument after the
// format: on the System V x86-64 and AArch64 Linux ABIs the leading arguments of a variadic call
// arrive exactly as for a non-variadic one, and the argument is read only when the format is
// exactly "%s" (ipm's FMUs always log that way).
type LoggerFn = unsafe extern "C" fn(
    *mut c_void,
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const c_char,
);

#[repr(C)]
struct CallbackFunctions {
    logger: LoggerFn,
    allocate_memory: unsafe extern "C" fn(usize, usize) -> *mut c_void,
    free_memory: unsafe extern "C" fn(*mut c_void),
    step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    component_environment: *mut c_void,
}

extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

unsafe extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    // SAFETY: calloc accepts any sizes and returns NULL on failure, which FMI allows.
    unsafe { calloc(n, size) }
}

unsafe extern "C" fn release(p: *mut c_void) {
    // SAFETY: p was returned by `allocate` (calloc) or is NULL, both valid for free.
    unsafe { free(p) }
}

unsafe extern "C" fn log_message(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    let text = |p: *const c_char| {
        if p.is_null() {
            String::new()
        } else {
            // SAFETY: FMI passes NUL-terminated strings valid for the duration of the call.
            unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
        }
    };
    let fmt = text(format);
    let message = if fmt == "%s" { text(arg) } else { fmt };
    let status = FmiStatus::from_c(status);
    let line = format!("[{}] {}: {}", text(instance), text(category), message);
    if status.is_ok() {
        tracing::debug!("{line}");
    } else {
        tracing::warn!(?status, "{line}");
        if !env.is_null() {
            // SAFETY: `env` is the componentEnvironment the master passed to fmi2Instantiate: a
            // `CallLog` boxed in the `FmuInstance` (or in `instantiate` while it runs), which
            // outlives the component (it is freed in `FmuInstance::drop` before the box).
            unsafe { &*(env as *const CallLog) }.push(&message);
        }
    }
}

#[derive(Clone, Copy)]
struct Functions {
    instantiate: unsafe extern "C" fn(
        *const c_char,
        c_int,
        *const c_char,
        *const c_char,
        *const CallbackFunctions,
        c_int,
        c_int,
    ) -> Component,
    free_instance: unsafe extern "C" fn(Component),
    setup_experiment: unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> c_int,
    enter_init: unsafe extern "C" fn(Component) -> c_int,
    exit_init: unsafe extern "C" fn(Component) -> c_int,
    terminate: unsafe extern "C" fn(Component) -> c_int,
    do_step: unsafe extern "C" fn(Component, f64, f64, c_int) -> c_int,
    get_real: unsafe extern "C" fn(Component, *const u32, usize, *mut f64) -> c_int,
    set_real: unsafe extern "C" fn(Component, *const u32, usize, *const f64) -> c_int,
    get_integer: unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> c_int,
    set_integer: unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> c_int,
    get_boolean: unsafe extern "C" fn(Component, *const u32, usize, *mut c_int) -> c_int,
    set_boolean: unsafe extern "C" fn(Component, *const u32, usize, *const c_int) -> c_int,
    set_string: unsafe extern "C" fn(Component, *const u32, usize, *const *const c_char) -> c_int,
}

/// An extracted and loaded FMU.
pub struct Fmu {
    fns: Functions,
    /// Its description.
    pub description: Description,
    /// Folder it was extracted to.
    pub dir: PathBuf,
    // Dropped last: the function pointers above point into it.
    _lib: Library,
}

impl Fmu {
    /// Extracts `fmu` into `dir` (created if needed; it should be private to this process, e.g.
    /// a fresh temporary folder, since the library is checked there and then loaded) and loads
    /// its library, with the default [`ExtractLimits`].
    pub fn load(fmu: &Path, dir: &Path) -> Result<Self, ImportError> {
        Self::load_with(fmu, dir, &ExtractLimits::default())
    }

    /// [`Fmu::load`] with explicit extraction limits.
    pub fn load_with(fmu: &Path, dir: &Path, limits: &ExtractLimits) -> Result<Self, ImportError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ImportError::Io { path, source }
        };
        let file = open_regular(fmu)?;
        fs::create_dir_all(dir).map_err(io(dir))?;
        extract(fmu, file, dir, limits)?;
        let md_path = dir.join("modelDescription.xml");
        let xml = fs::read_to_string(&md_path).map_err(io(&md_path))?;
        let description = Description::parse(&xml).map_err(|source| ImportError::Description {
            path: fmu.to_path_buf(),
            source,
        })?;
        let lib_name = format!("binaries/linux64/{}.so", description.model_identifier);
        let lib_path = dir.join(&lib_name);
        let lib_err = |what: &str, e: libloading::Error| ImportError::Library {
            path: fmu.to_path_buf(),
            what: what.to_string(),
            message: e.to_string(),
        };
        if !lib_path.is_file() {
            return Err(ImportError::Library {
                path: fmu.to_path_buf(),
                what: lib_name,
                message:
                    "the archive has no such file (this master runs Linux x86-64/AArch64 binaries)"
                        .into(),
            });
        }
        elf_problem(&lib_path).map_err(|message| ImportError::Library {
            path: fmu.to_path_buf(),
            what: lib_name.clone(),
            message,
        })?;
        // SAFETY: loading runs the library's initialisers; an FMU's library is built to be loaded
        // by importers and this is the contract of the .fmu we were given. `check_elf` has just
        // checked that every segment the loader maps lies inside the file, and the file sits in
        // the private extraction folder, so it cannot shrink before the mapping (a truncated
        // library would otherwise fault with SIGBUS when the loader touches a missing page).
        let lib = unsafe { Library::new(&lib_path) }.map_err(|e| lib_err(&lib_name, e))?;
        macro_rules! sym {
            ($name:literal) => {
                // SAFETY: the symbol is an FMI 2.0 function whose C signature matches the field's
                // type (fmi2Functions.h); the pointer stays valid while `lib` is loaded, and `Fmu`
                // owns `lib` for as long as it hands out these pointers.
                *unsafe { lib.get(concat!($name, "\0").as_bytes()) }
                    .map_err(|e| lib_err($name, e))?
            };
        }
        let fns = Functions {
            instantiate: sym!("fmi2Instantiate"),
            free_instance: sym!("fmi2FreeInstance"),
            setup_experiment: sym!("fmi2SetupExperiment"),
            enter_init: sym!("fmi2EnterInitializationMode"),
            exit_init: sym!("fmi2ExitInitializationMode"),
            terminate: sym!("fmi2Terminate"),
            do_step: sym!("fmi2DoStep"),
            get_real: sym!("fmi2GetReal"),
            set_real: sym!("fmi2SetReal"),
            get_integer: sym!("fmi2GetInteger"),
            set_integer: sym!("fmi2SetInteger"),
            get_boolean: sym!("fmi2GetBoolean"),
            set_boolean: sym!("fmi2SetBoolean"),
            set_string: sym!("fmi2SetString"),
        };
        Ok(Self {
            fns,
            description,
            dir: dir.to_path_buf(),
            _lib: lib,
        })
    }

    /// Instantiates a Co-Simulation instance named `name`.
    pub fn instantiate(&self, name: &str) -> Result<FmuInstance<'_>, ImportError> {
        let cname = CString::new(name).map_err(|_| ImportError::Nul(name.into()))?;
        let guid = CString::new(self.description.guid.clone())
            .map_err(|_| ImportError::Nul(self.description.guid.clone()))?;
        let uri = format!("file://{}", self.dir.join("resources").display());
        let uri = CString::new(uri.clone()).map_err(|_| ImportError::Nul(uri))?;
        let log = Box::new(CallLog::default());
        let callbacks = Box::new(CallbackFunctions {
            logger: log_message,
            allocate_memory: allocate,
            free_memory: release,
            step_finished: None,
            component_environment: &*log as *const CallLog as *mut c_void,
        });
        // SAFETY: every pointer argument is a valid NUL-terminated string or the callbacks struct;
        // it and the log it points to are boxed and kept alive in the returned FmuInstance for as
        // long as the component.
        let c = unsafe {
            (self.fns.instantiate)(
                cname.as_ptr(),
                1,
                guid.as_ptr(),
                uri.as_ptr(),
                &*callbacks,
                0,
                0,
            )
        };
        if c.is_null() {
            return Err(ImportError::Instantiate {
                instance: name.into(),
                reason: log.take(),
            });
        }
        Ok(FmuInstance {
            fmu: self,
            c,
            name: name.into(),
            _callbacks: callbacks,
            log,
        })
    }
}

/// Opens `path` for reading if it is a regular file (or a link to one). On Linux the open does
/// not block, so a FIFO is reported instead of waiting for a writer that never comes.
pub(crate) fn open_regular(path: &Path) -> Result<fs::File, ImportError> {
    let mut options = fs::OpenOptions::new();
    options.read(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        // O_NONBLOCK (the same value on every Linux architecture Rust supports): opening a
        // FIFO returns at once; on a regular file it changes nothing for reads.
        options.custom_flags(0o4000);
    }
    let file = options.open(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    // The type of what was opened, not of what the name pointed to a moment before.
    let meta = file.metadata().map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let ft = meta.file_type();
    if ft.is_file() {
        return Ok(file);
    }
    let kind = if ft.is_dir() {
        "a directory"
    } else {
        special_kind(&ft)
    };
    Err(ImportError::NotAFile {
        path: path.to_path_buf(),
        kind,
    })
}

#[cfg(unix)]
fn special_kind(ft: &fs::FileType) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    if ft.is_fifo() {
        "a FIFO"
    } else if ft.is_socket() {
        "a socket"
    } else if ft.is_block_device() {
        "a block device"
    } else if ft.is_char_device() {
        "a character device"
    } else {
        "not a regular file"
    }
}

#[cfg(not(unix))]
fn special_kind(_: &fs::FileType) -> &'static str {
    "not a regular file"
}

/// Extracts every entry of the archive into `dir`, refusing anything that could write or point
/// outside it or fill the disk (see [`ExtractLimits`]).
fn extract(
    fmu: &Path,
    file: fs::File,
    dir: &Path,
    limits: &ExtractLimits,
) -> Result<(), ImportError> {
    let bad = |message: String| ImportError::Archive {
        path: fmu.to_path_buf(),
        message,
    };
    let mut zip = zip::ZipArchive::new(file).map_err(|e| bad(e.to_string()))?;
    if zip.len() > limits.max_entries {
        return Err(bad(format!(
            "{} entries, more than the {} allowed",
            zip.len(),
            limits.max_entries
        )));
    }
    let mut total: u64 = 0;
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .map_err(|e| bad(format!("entry {i}: {e}")))?;
        let name = entry.name().escape_debug().to_string();
        // Unix file type bits of the entry's external attributes: only plain files and folders.
        let kind = entry.unix_mode().map_or(0, |m| m & 0o170_000);
        if entry.is_symlink() || kind == 0o120_000 {
            return Err(bad(format!(
                "entry `{name}` is a symbolic link: refused (it could point outside the archive)"
            )));
        }
        if !matches!(kind, 0 | 0o100_000 | 0o040_000) {
            return Err(bad(format!(
                "entry `{name}` is a special file (mode {kind:o}): refused"
            )));
        }
        let rel = entry.enclosed_name().ok_or_else(|| {
            bad(format!(
                "entry `{name}` has an absolute path or climbs out with `..`: refused"
            ))
        })?;
        let target = dir.join(&rel);
        let io = |source| ImportError::Io {
            path: target.clone(),
            source,
        };
        if entry.is_dir() {
            fs::create_dir_all(&target).map_err(io)?;
            continue;
        }
        if let Some(parent) = target.parent() {
            fs::create_dir_all(parent).map_err(io)?;
        }
        // create_new: never write through something already there (a second entry of the
        // same name).
        let mut out = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&target)
            .map_err(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    bad(format!("entry `{name}` appears twice"))
                } else {
                    io(e)
                }
            })?;
        let budget = limits
            .max_entry_bytes
            .min(limits.max_total_bytes.saturating_sub(total));
        let claimed = entry.size();
        // One byte over the budget is enough to know it is exceeded.
        let mut reader = (&mut entry).take(budget.saturating_add(1));
        let written = copy(&mut reader, &mut out).map_err(|e| match e {
            Copy::Read(e) => bad(format!("entry `{name}`: {e}")),
            Copy::Write(e) => io(e),
        })?;
        if written > budget {
            return Err(bad(format!(
                "entry `{name}` expands to more than {budget} bytes (the header says {claimed}); limits: {} bytes per entry, {} bytes in all",
                limits.max_entry_bytes, limits.max_total_bytes
            )));
        }
        total += written;
    }
    Ok(())
}

enum Copy {
    Read(std::io::Error),
    Write(std::io::Error),
}

/// `io::copy` that says which side failed (a corrupt entry or a full disk).
fn copy(from: &mut impl Read, to: &mut impl Write) -> Result<u64, Copy> {
    let mut buf = vec![0u8; 64 << 10];
    let mut n = 0u64;
    loop {
        let k = match from.read(&mut buf) {
            Ok(0) => break,
            Ok(k) => k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(Copy::Read(e)),
        };
        to.write_all(&buf[..k]).map_err(Copy::Write)?;
        n += k as u64;
    }
    to.flush().map_err(Copy::Write)?;
    Ok(n)
}

/// The ELF machine of this build (`e_machine`).
const ELF_MACHINE: Option<u16> = if cfg!(target_arch = "x86_64") {
    Some(62)
} else if cfg!(target_arch = "aarch64") {
    Some(183)
} else {
    None
};

/// Checks that `path` is a complete 64-bit little-endian ELF shared object for this machine:
/// the program header table, every segment's file range (what the loader maps) and the section
/// header table lie inside the file. The dynamic loader trusts these offsets: a segment past the
/// end of the file is mapped anyway and the first access to it raises SIGBUS in the master,
/// which no error handling can catch. Section headers sit at the very end of a library, so any
/// truncation is caught there even when the segments survive.
pub fn check_elf(path: &Path) -> Result<(), ImportError> {
    elf_problem(path).map_err(|message| ImportError::Library {
        path: path.to_path_buf(),
        what: "library".into(),
        message,
    })
}

fn elf_problem(path: &Path) -> Result<(), String> {
    let mut file = open_regular(path).map_err(|e| e.to_string())?;
    let len = file.metadata().map_err(|e| e.to_string())?.len();
    let mut read_at = |offset: u64, size: u64, what: &str| -> Result<Vec<u8>, String> {
        use std::io::{Seek, SeekFrom};
        if offset.checked_add(size).is_none_or(|end| end > len) {
            return Err(format!(
                "not a complete ELF file: the {what} (bytes {offset}..+{size}) lies past its end ({len} bytes): truncated or corrupt"
            ));
        }
        let mut buf = vec![0u8; size as usize];
        file.seek(SeekFrom::Start(offset))
            .and_then(|_| file.read_exact(&mut buf))
            .map_err(|e| format!("reading the {what}: {e}"))?;
        Ok(buf)
    };
    let h = read_at(0, 64, "ELF header")?;
    let u16_at = |b: &[u8], o: usize| u16::from_le_bytes([b[o], b[o + 1]]);
    let u32_at = |b: &[u8], o: usize| u32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]);
    let u64_at = |b: &[u8], o: usize| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[o..o + 8]);
        u64::from_le_bytes(a)
    };
    if h[..4] != *b"\x7fELF" {
        return Err("not an ELF file".into());
    }
    if h[4] != 2 || h[5] != 1 {
        return Err(format!(
            "not a 64-bit little-endian ELF file (class {}, data {})",
            h[4], h[5]
        ));
    }
    let (e_type, machine) = (u16_at(&h, 16), u16_at(&h, 18));
    if e_type != 3 {
        return Err(format!("ELF type {e_type}, not a shared object (3)"));
    }
    if let Some(want) = ELF_MACHINE {
        if machine != want {
            return Err(format!(
                "built for ELF machine {machine}, this master runs on {want}"
            ));
        }
    }
    let (phoff, shoff) = (u64_at(&h, 32), u64_at(&h, 40));
    let (phentsize, phnum) = (u16_at(&h, 54), u16_at(&h, 56));
    let (shentsize, shnum) = (u16_at(&h, 58), u16_at(&h, 60));
    if phentsize != 56 || phnum == 0 {
        return Err(format!(
            "program header table of {phnum} entries of {phentsize} bytes (expected entries of 56)"
        ));
    }
    let ph = read_at(phoff, 56 * u64::from(phnum), "program header table")?;
    for (i, p) in ph.chunks_exact(56).enumerate() {
        let (p_type, offset, filesz) = (u32_at(p, 0), u64_at(p, 8), u64_at(p, 32));
        // PT_LOAD, PT_DYNAMIC, PT_INTERP, PT_NOTE, PT_GNU_EH_FRAME...: whatever names file
        // bytes must have them (PT_GNU_STACK and the like have filesz 0).
        if filesz > 0 && offset.checked_add(filesz).is_none_or(|end| end > len) {
            return Err(format!(
                "not a complete ELF file: segment {i} (type {p_type:#x}) needs bytes {offset}..{} but the file has {len}: truncated or corrupt",
                offset.saturating_add(filesz)
            ));
        }
    }
    if shoff != 0 {
        if shentsize != 64 {
            return Err(format!(
                "section headers of {shentsize} bytes (expected 64)"
            ));
        }
        // shnum 0 with a table means the count is in the first header (extended numbering);
        // at least that one must be there.
        let count = u64::from(shnum.max(1));
        read_at(shoff, 64 * count, "section header table")?;
    }
    Ok(())
}

/// A live FMU instance; freed on drop.
pub struct FmuInstance<'a> {
    fmu: &'a Fmu,
    c: Component,
    /// FmuInstance name.
    pub name: String,
    _callbacks: Box<CallbackFunctions>,
    // Dropped after `Drop::drop` has freed the component, which may log until then.
    log: Box<CallLog>,
}

impl FmuInstance<'_> {
    /// Forgets what was logged before the call about to be made, so a failure's reason is its
    /// own.
    fn begin(&self) {
        self.log.clear();
    }

    fn failed(&self, function: &'static str, status: FmiStatus) -> ImportError {
        ImportError::Call {
            instance: self.name.clone(),
            function,
            status,
            reason: self.log.take(),
        }
    }

    fn check(&self, function: &'static str, code: c_int) -> Result<FmiStatus, ImportError> {
        let status = FmiStatus::from_c(code);
        match status {
            FmiStatus::Ok | FmiStatus::Warning | FmiStatus::Discard => Ok(status),
            _ => Err(self.failed(function, status)),
        }
    }

    fn ok(&self, function: &'static str, code: c_int) -> Result<(), ImportError> {
        match self.check(function, code)? {
            FmiStatus::Discard => Err(self.failed(function, FmiStatus::Discard)),
            _ => Ok(()),
        }
    }

    /// What the instance logged with a non-OK status since the last call began (for example
    /// why it discarded a step); empties the log.
    pub fn take_log(&self) -> String {
        self.log.take()
    }

    /// fmi2SetupExperiment, fmi2EnterInitializationMode.
    pub fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), ImportError> {
        let (defined, stop) = stop.map_or((0, 0.0), |s| (1, s));
        self.begin();
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.setup_experiment)(self.c, 0, 0.0, start, defined, stop) };
        self.ok("fmi2SetupExperiment", code)?;
        self.begin();
        // SAFETY: as above.
        let code = unsafe { (self.fmu.fns.enter_init)(self.c) };
        self.ok("fmi2EnterInitializationMode", code)
    }

    /// fmi2ExitInitializationMode.
    pub fn exit_init(&mut self) -> Result<(), ImportError> {
        self.begin();
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.exit_init)(self.c) };
        self.ok("fmi2ExitInitializationMode", code)
    }

    /// fmi2DoStep; `Ok(false)` when the FMU discards the step (for example, it ended the run).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<bool, ImportError> {
        self.begin();
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.do_step)(self.c, t, h, 1) };
        Ok(self.check("fmi2DoStep", code)? != FmiStatus::Discard)
    }

    /// fmi2GetReal for one reference.
    pub fn get_real(&self, vr: u32) -> Result<f64, ImportError> {
        let mut v = 0.0;
        self.begin();
        // SAFETY: one valid reference and one writable f64.
        let code = unsafe { (self.fmu.fns.get_real)(self.c, &vr, 1, &mut v) };
        self.ok("fmi2GetReal", code).map(|_| v)
    }

    /// fmi2SetReal for one reference.
    pub fn set_real(&mut self, vr: u32, v: f64) -> Result<(), ImportError> {
        self.begin();
        // SAFETY: one valid reference and one readable f64.
        let code = unsafe { (self.fmu.fns.set_real)(self.c, &vr, 1, &v) };
        self.ok("fmi2SetReal", code)
    }

    /// fmi2GetInteger for one reference.
    pub fn get_integer(&self, vr: u32) -> Result<i32, ImportError> {
        let mut v: c_int = 0;
        self.begin();
        // SAFETY: one valid reference and one writable int.
        let code = unsafe { (self.fmu.fns.get_integer)(self.c, &vr, 1, &mut v) };
        self.ok("fmi2GetInteger", code).map(|_| v)
    }

    /// fmi2SetInteger for one reference.
    pub fn set_integer(&mut self, vr: u32, v: i32) -> Result<(), ImportError> {
        self.begin();
        // SAFETY: one valid reference and one readable int.
        let code = unsafe { (self.fmu.fns.set_integer)(self.c, &vr, 1, &v) };
        self.ok("fmi2SetInteger", code)
    }

    /// fmi2GetBoolean for one reference.
    pub fn get_boolean(&self, vr: u32) -> Result<bool, ImportError> {
        let mut v: c_int = 0;
        self.begin();
        // SAFETY: one valid reference and one writable fmi2Boolean (int).
        let code = unsafe { (self.fmu.fns.get_boolean)(self.c, &vr, 1, &mut v) };
        self.ok("fmi2GetBoolean", code).map(|_| v != 0)
    }

    /// fmi2SetBoolean for one reference.
    pub fn set_boolean(&mut self, vr: u32, v: bool) -> Result<(), ImportError> {
        let b = c_int::from(v);
        self.begin();
        // SAFETY: one valid reference and one readable fmi2Boolean (int).
        let code = unsafe { (self.fmu.fns.set_boolean)(self.c, &vr, 1, &b) };
        self.ok("fmi2SetBoolean", code)
    }

    /// fmi2SetString for one reference.
    pub fn set_string(&mut self, vr: u32, v: &str) -> Result<(), ImportError> {
        let s = CString::new(v).map_err(|_| ImportError::Nul(v.into()))?;
        let p = s.as_ptr();
        self.begin();
        // SAFETY: one valid reference and one NUL-terminated string the FMU copies.
        let code = unsafe { (self.fmu.fns.set_string)(self.c, &vr, 1, &p) };
        self.ok("fmi2SetString", code)
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> Result<(), ImportError> {
        self.begin();
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.terminate)(self.c) };
        self.ok("fmi2Terminate", code)
    }
}

impl Drop for FmuInstance<'_> {
    fn drop(&mut self) {
        // SAFETY: `self.c` is live and freed exactly once, here; FMI allows freeing from any state.
        unsafe { (self.fmu.fns.free_instance)(self.c) }
    }
}
