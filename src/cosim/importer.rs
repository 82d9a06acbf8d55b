//! Loads an FMI 2.0 Co-Simulation FMU and calls its C API: the master's FFI boundary.
//!
//! The .fmu is extracted into a folder, its `binaries/linux64/<modelIdentifier>.so` is loaded with
//! `dlopen` (libloading) and the functions the master needs are resolved once. Every `unsafe`
//! block calls a resolved FMI function with arguments that satisfy the FMI 2.0 contract.

use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::fs;
use std::path::{Path, PathBuf};

use libloading::Library;

use super::description::{Description, DescriptionError};

/// FMI 2.0 status codes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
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

impl Status {
    fn from_c(code: c_int) -> Self {
        match code {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            4 => Status::Fatal,
            c => Status::Other(c),
        }
    }

    /// OK or Warning.
    pub fn is_ok(self) -> bool {
        matches!(self, Status::Ok | Status::Warning)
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
    #[error("{instance}: {function} returned {status:?}")]
    Call {
        /// Instance name.
        instance: String,
        /// Function name.
        function: &'static str,
        /// Status.
        status: Status,
    },
    /// fmi2Instantiate returned NULL.
    #[error("{instance}: fmi2Instantiate failed (NULL)")]
    Instantiate {
        /// Instance name.
        instance: String,
    },
    /// A name with an interior NUL.
    #[error("string `{0}` contains a NUL byte")]
    Nul(String),
}

type Component = *mut c_void;
// The logger is variadic in C. The master declares it with one explicit argument after the
// format: on the System V x86-64 and AArch64 Linux ABIs the leading arguments of a variadic call
// arrive exactly as for a non-variadic one, and the argument is read only when the format is
// exactly "%s" (ipm's FMUs always log that way).
type Logger = unsafe extern "C" fn(
    *mut c_void,
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const c_char,
);

#[repr(C)]
struct CallbackFunctions {
    logger: Logger,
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
    _env: *mut c_void,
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
    let status = Status::from_c(status);
    let line = format!("[{}] {}: {}", text(instance), text(category), message);
    if status.is_ok() {
        tracing::debug!("{line}");
    } else {
        tracing::warn!(?status, "{line}");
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
    /// Extracts `fmu` into `dir` (created if needed) and loads its library.
    pub fn load(fmu: &Path, dir: &Path) -> Result<Self, ImportError> {
        let io = |path: &Path| {
            let path = path.to_path_buf();
            move |source| ImportError::Io { path, source }
        };
        let file = fs::File::open(fmu).map_err(io(fmu))?;
        let archive_err = |e: zip::result::ZipError| ImportError::Archive {
            path: fmu.to_path_buf(),
            message: e.to_string(),
        };
        let mut zip = zip::ZipArchive::new(file).map_err(archive_err)?;
        fs::create_dir_all(dir).map_err(io(dir))?;
        zip.extract(dir).map_err(archive_err)?;
        let md_path = dir.join("modelDescription.xml");
        let xml = fs::read_to_string(&md_path).map_err(io(&md_path))?;
        let description = Description::parse(&xml).map_err(|source| ImportError::Description {
            path: md_path.clone(),
            source,
        })?;
        let lib_path = dir
            .join("binaries")
            .join("linux64")
            .join(format!("{}.so", description.model_identifier));
        let lib_err = |what: &str, e: libloading::Error| ImportError::Library {
            path: lib_path.clone(),
            what: what.to_string(),
            message: e.to_string(),
        };
        // SAFETY: loading runs the library's initialisers; an FMU's library is built to be loaded
        // by importers and this is the contract of the .fmu we were given.
        let lib = unsafe { Library::new(&lib_path) }.map_err(|e| lib_err("library", e))?;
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
    pub fn instantiate(&self, name: &str) -> Result<Instance<'_>, ImportError> {
        let cname = CString::new(name).map_err(|_| ImportError::Nul(name.into()))?;
        let guid = CString::new(self.description.guid.clone())
            .map_err(|_| ImportError::Nul(self.description.guid.clone()))?;
        let uri = format!("file://{}", self.dir.join("resources").display());
        let uri = CString::new(uri.clone()).map_err(|_| ImportError::Nul(uri))?;
        let callbacks = Box::new(CallbackFunctions {
            logger: log_message,
            allocate_memory: allocate,
            free_memory: release,
            step_finished: None,
            component_environment: std::ptr::null_mut(),
        });
        // SAFETY: every pointer argument is a valid NUL-terminated string or the callbacks struct,
        // which is boxed and kept alive in the returned Instance for as long as the component.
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
            });
        }
        Ok(Instance {
            fmu: self,
            c,
            name: name.into(),
            _callbacks: callbacks,
        })
    }
}

/// A live FMU instance; freed on drop.
pub struct Instance<'a> {
    fmu: &'a Fmu,
    c: Component,
    /// Instance name.
    pub name: String,
    _callbacks: Box<CallbackFunctions>,
}

impl Instance<'_> {
    fn check(&self, function: &'static str, code: c_int) -> Result<Status, ImportError> {
        let status = Status::from_c(code);
        match status {
            Status::Ok | Status::Warning | Status::Discard => Ok(status),
            _ => Err(ImportError::Call {
                instance: self.name.clone(),
                function,
                status,
            }),
        }
    }

    fn ok(&self, function: &'static str, code: c_int) -> Result<(), ImportError> {
        match self.check(function, code)? {
            Status::Discard => Err(ImportError::Call {
                instance: self.name.clone(),
                function,
                status: Status::Discard,
            }),
            _ => Ok(()),
        }
    }

    /// fmi2SetupExperiment, fmi2EnterInitializationMode.
    pub fn setup(&mut self, start: f64, stop: Option<f64>) -> Result<(), ImportError> {
        let (defined, stop) = stop.map_or((0, 0.0), |s| (1, s));
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.setup_experiment)(self.c, 0, 0.0, start, defined, stop) };
        self.ok("fmi2SetupExperiment", code)?;
        // SAFETY: as above.
        let code = unsafe { (self.fmu.fns.enter_init)(self.c) };
        self.ok("fmi2EnterInitializationMode", code)
    }

    /// fmi2ExitInitializationMode.
    pub fn exit_init(&mut self) -> Result<(), ImportError> {
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.exit_init)(self.c) };
        self.ok("fmi2ExitInitializationMode", code)
    }

    /// fmi2DoStep; `Ok(false)` when the FMU discards the step (for example, it ended the run).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<bool, ImportError> {
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.do_step)(self.c, t, h, 1) };
        Ok(self.check("fmi2DoStep", code)? != Status::Discard)
    }

    /// fmi2GetReal for one reference.
    pub fn get_real(&self, vr: u32) -> Result<f64, ImportError> {
        let mut v = 0.0;
        // SAFETY: one valid reference and one writable f64.
        let code = unsafe { (self.fmu.fns.get_real)(self.c, &vr, 1, &mut v) };
        self.ok("fmi2GetReal", code).map(|_| v)
    }

    /// fmi2SetReal for one reference.
    pub fn set_real(&mut self, vr: u32, v: f64) -> Result<(), ImportError> {
        // SAFETY: one valid reference and one readable f64.
        let code = unsafe { (self.fmu.fns.set_real)(self.c, &vr, 1, &v) };
        self.ok("fmi2SetReal", code)
    }

    /// fmi2GetInteger for one reference.
    pub fn get_integer(&self, vr: u32) -> Result<i32, ImportError> {
        let mut v: c_int = 0;
        // SAFETY: one valid reference and one writable int.
        let code = unsafe { (self.fmu.fns.get_integer)(self.c, &vr, 1, &mut v) };
        self.ok("fmi2GetInteger", code).map(|_| v)
    }

    /// fmi2SetInteger for one reference.
    pub fn set_integer(&mut self, vr: u32, v: i32) -> Result<(), ImportError> {
        // SAFETY: one valid reference and one readable int.
        let code = unsafe { (self.fmu.fns.set_integer)(self.c, &vr, 1, &v) };
        self.ok("fmi2SetInteger", code)
    }

    /// fmi2GetBoolean for one reference.
    pub fn get_boolean(&self, vr: u32) -> Result<bool, ImportError> {
        let mut v: c_int = 0;
        // SAFETY: one valid reference and one writable fmi2Boolean (int).
        let code = unsafe { (self.fmu.fns.get_boolean)(self.c, &vr, 1, &mut v) };
        self.ok("fmi2GetBoolean", code).map(|_| v != 0)
    }

    /// fmi2SetBoolean for one reference.
    pub fn set_boolean(&mut self, vr: u32, v: bool) -> Result<(), ImportError> {
        let b = c_int::from(v);
        // SAFETY: one valid reference and one readable fmi2Boolean (int).
        let code = unsafe { (self.fmu.fns.set_boolean)(self.c, &vr, 1, &b) };
        self.ok("fmi2SetBoolean", code)
    }

    /// fmi2SetString for one reference.
    pub fn set_string(&mut self, vr: u32, v: &str) -> Result<(), ImportError> {
        let s = CString::new(v).map_err(|_| ImportError::Nul(v.into()))?;
        let p = s.as_ptr();
        // SAFETY: one valid reference and one NUL-terminated string the FMU copies.
        let code = unsafe { (self.fmu.fns.set_string)(self.c, &vr, 1, &p) };
        self.ok("fmi2SetString", code)
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> Result<(), ImportError> {
        // SAFETY: `self.c` is a live component of this FMU.
        let code = unsafe { (self.fmu.fns.terminate)(self.c) };
        self.ok("fmi2Terminate", code)
    }
}

impl Drop for Instance<'_> {
    fn drop(&mut self) {
        // SAFETY: `self.c` is live and freed exactly once, here; FMI allows freeing from any state.
        unsafe { (self.fmu.fns.free_instance)(self.c) }
    }
}
