//! The guard around every entry point: turns the component pointer back into an instance,
//! checks the life-cycle state, catches panics (none may unwind into C: a caught panic makes the
//! instance Fatal), logs failures with the function's name, and moves to the error state when a
//! call fails. Also the helpers that read C arrays and strings defensively.

use std::any::Any;
use std::ffi::c_char;
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::instance::{CallOutcome, Failure, Instance, Status};
use crate::logger::Level;
use crate::machine::Call;
use crate::types::{Fmi2Component, Fmi2Status, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL, FMI2_OK};

/// Longest C string read from an importer (names, GUIDs, URIs, string values), in bytes.
pub const MAX_C_STRING: usize = 1 << 20;

/// The text of a panic payload.
fn panic_text(payload: &(dyn Any + Send)) -> &str {
    payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("unknown panic")
}

/// Runs `body` and returns `fallback` if it panics (for the functions without an instance).
pub fn guarded<R>(fallback: R, body: impl FnOnce() -> R) -> R {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(fallback)
}

/// The live instance behind `c`, if `c` is one.
///
/// # Safety
/// `c` must be NULL or a pointer returned by `fmi2Instantiate` (the FMI contract); the tag
/// check then also rejects an instance that was already freed while its memory is still mapped.
pub unsafe fn instance_ptr(c: Fmi2Component) -> Option<*mut Instance> {
    let ptr = c.cast::<Instance>();
    if ptr.is_null() || !ptr.is_aligned() {
        return None;
    }
    // SAFETY: by the contract above `ptr` points to an `Instance` we allocated; no other
    // reference to it exists during this call (FMI forbids concurrent calls on one instance).
    let live = unsafe { (*ptr).is_live() };
    live.then_some(ptr)
}

/// Runs the FMI function `call` on the instance behind `c`: state-mask check, panic guard,
/// failure logging and the transition to the error (or fatal) state.
///
/// # Safety
/// `c` as for [`instance_ptr`]; `body` may only dereference pointers the importer passed
/// to this very call.
pub unsafe fn with_instance(
    c: Fmi2Component,
    call: Call,
    body: impl FnOnce(&mut Instance) -> CallOutcome,
) -> Fmi2Status {
    // SAFETY: forwarded contract of this function.
    let Some(ptr) = (unsafe { instance_ptr(c) }) else {
        // No instance, so no logger to tell: the status is all the importer gets.
        return FMI2_ERROR;
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: `ptr` is a live instance (checked above) and this is the only reference to it
        // for the duration of the call.
        let instance = unsafe { &mut *ptr };
        let state = instance.machine();
        if !call.allowed_in(state) {
            let allowed: Vec<String> = call
                .allowed_states()
                .iter()
                .map(|m| format!("{m:?}"))
                .collect();
            let allowed = if allowed.is_empty() {
                "never (not supported)".to_string()
            } else {
                allowed.join(", ")
            };
            let message = format!(
                "{}: Illegal call sequence: the instance is {state:?}; allowed in {allowed}",
                call.name()
            );
            return Err(Failure(message));
        }
        body(instance)
    }));
    // SAFETY: as above; the closure that borrowed the instance has ended.
    let instance = unsafe { &mut *ptr };
    match result {
        Ok(Ok(Status::Ok)) => FMI2_OK,
        Ok(Ok(Status::Discard)) => FMI2_DISCARD,
        Ok(Err(Failure(message))) => {
            let message = if message.starts_with("fmi2") {
                message
            } else {
                format!("{}: {message}", call.name())
            };
            // Logging must not unwind either; a panicking logger path just stays silent.
            let _ = catch_unwind(AssertUnwindSafe(|| instance.log(Level::Error, &message)));
            instance.enter_error();
            FMI2_ERROR
        }
        Err(payload) => {
            instance.enter_fatal();
            let message = format!(
                "{}: internal error, the instance is unusable: {}",
                call.name(),
                panic_text(&*payload)
            );
            let _ = catch_unwind(AssertUnwindSafe(|| instance.log(Level::Fatal, &message)));
            FMI2_FATAL
        }
    }
}

/// A C array of `n` elements as a slice: empty when `n == 0` (whatever `ptr` is), a failure
/// when `ptr` is NULL or `n` is impossibly large.
///
/// # Safety
/// If `n > 0` and `ptr` is not NULL, `ptr` must point to `n` initialised elements that stay
/// valid and unaliased by writes for `'a`.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], Failure> {
    if n == 0 {
        return Ok(&[]);
    }
    check_array(ptr.is_null(), ptr.is_aligned(), n, size_of::<T>(), what)?;
    // SAFETY: non-NULL, aligned, and the length fits isize (checked); validity per the contract.
    Ok(unsafe { std::slice::from_raw_parts(ptr, n) })
}

/// Like [`slice`], for an output array.
///
/// # Safety
/// If `n > 0` and `ptr` is not NULL, `ptr` must point to `n` writable elements not otherwise
/// referenced for `'a`.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Failure> {
    if n == 0 {
        return Ok(&mut []);
    }
    check_array(ptr.is_null(), ptr.is_aligned(), n, size_of::<T>(), what)?;
    // SAFETY: non-NULL, aligned, length fits isize (checked); exclusivity per the contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
}

fn check_array(
    null: bool,
    aligned: bool,
    n: usize,
    size: usize,
    what: &str,
) -> Result<(), Failure> {
    if null {
        return Err(Failure(format!(
            "{what} is NULL but {n} values were announced"
        )));
    }
    if !aligned {
        return Err(Failure(format!(
            "{what} is not aligned for its element type"
        )));
    }
    if n > isize::MAX as usize / size.max(1) {
        return Err(Failure(format!("{n} values in {what} cannot exist")));
    }
    Ok(())
}

/// A NUL-terminated C string as bytes, reading at most [`MAX_C_STRING`] bytes; `None` for NULL.
///
/// # Safety
/// `ptr` must be NULL or point to a NUL-terminated string (the FMI contract for `fmi2String`).
pub unsafe fn c_bytes<'a>(ptr: *const c_char, what: &str) -> Result<Option<&'a [u8]>, Failure> {
    if ptr.is_null() {
        return Ok(None);
    }
    let bytes = ptr.cast::<u8>();
    let mut n = 0;
    // SAFETY: the string is NUL-terminated, so every byte up to and including the NUL is
    // readable; the loop stops at the NUL (or earlier, at the limit).
    while n < MAX_C_STRING && unsafe { *bytes.add(n) } != 0 {
        n += 1;
    }
    if n == MAX_C_STRING {
        return Err(Failure(format!(
            "{what} is longer than {MAX_C_STRING} bytes"
        )));
    }
    // SAFETY: the `n` bytes before the NUL were just read, so they are valid for reads.
    Ok(Some(unsafe { std::slice::from_raw_parts(bytes, n) }))
}

/// A NUL-terminated UTF-8 C string; `None` for NULL.
///
/// # Safety
/// As for [`c_bytes`].
pub unsafe fn c_str<'a>(ptr: *const c_char, what: &str) -> Result<Option<&'a str>, Failure> {
    // SAFETY: forwarded contract.
    match unsafe { c_bytes(ptr, what) }? {
        None => Ok(None),
        Some(b) => std::str::from_utf8(b)
            .map(Some)
            .map_err(|_| Failure(format!("{what} is not valid UTF-8"))),
    }
}
