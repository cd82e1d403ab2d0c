//! The importer's arguments: pointers with lengths, output arguments, C strings, the
//! instantiation token and `SetDebugLogging`'s category names.

use std::borrow::Cow;
use std::ffi::{c_char, CStr};

use crate::{refuse, Failure, Log, Status};

/// The `n` elements at `ptr` as a slice. NULL is fine for `n = 0`; NULL with `n > 0` is refused
/// with a message naming the argument.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` readable, initialized elements.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], Failure> {
    if n == 0 {
        Ok(&[])
    } else if ptr.is_null() {
        refuse(format!("{what} is NULL but its length is {n}"))
    } else {
        Ok(std::slice::from_raw_parts(ptr, n))
    }
}

/// The `n` elements at `ptr` as a mutable slice; NULL as for [`slice()`].
///
/// # Safety
/// A non-NULL `ptr` must point to `n` writable elements.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Failure> {
    if n == 0 {
        Ok(&mut [])
    } else if ptr.is_null() {
        refuse(format!("{what} is NULL but its length is {n}"))
    } else {
        Ok(std::slice::from_raw_parts_mut(ptr, n))
    }
}

/// Writes `value` through an output argument; a NULL output argument is refused.
///
/// # Safety
/// A non-NULL `ptr` must be writable.
pub unsafe fn put<T>(ptr: *mut T, value: T, what: &str) -> Result<(), Failure> {
    match ptr.as_mut() {
        Some(slot) => {
            *slot = value;
            Ok(())
        }
        None => refuse(format!("output argument {what} is NULL")),
    }
}

/// A C string as text (lossy); `None` for NULL.
///
/// # Safety
/// A non-NULL `ptr` must point to a NUL-terminated string.
pub unsafe fn text<'a>(ptr: *const c_char) -> Option<Cow<'a, str>> {
    (!ptr.is_null()).then(|| CStr::from_ptr(ptr).to_string_lossy())
}

/// Checks the GUID / instantiation token given to Instantiate (`what` names the argument)
/// against the FMU's own, `expected`.
pub fn check_token(token: Option<&str>, expected: &str, what: &str) -> Result<(), String> {
    match token {
        Some(t) if t == expected => Ok(()),
        Some(t) => Err(format!(
            "{what} '{t}' does not match this FMU's '{expected}': the modelDescription.xml belongs to another build"
        )),
        None => Err(format!("{what} is NULL (expected '{expected}')")),
    }
}

/// `SetDebugLogging` with C category names (see [`Log::set_debug_logging`]).
///
/// # Safety
/// Pointer arguments as the FMI standard defines them.
pub unsafe fn set_debug_logging(
    log: &mut Log,
    on: bool,
    n: usize,
    categories: *const *const c_char,
) -> Result<Status, Failure> {
    let names = slice(categories, n, "categories")?
        .iter()
        .map(|&p| text(p).ok_or_else(|| Failure::Refused("a category name is NULL".into())))
        .collect::<Result<Vec<_>, _>>()?;
    let names: Vec<&str> = names.iter().map(|s| s.as_ref()).collect();
    log.set_debug_logging(on, &names)
        .map_err(Failure::Refused)?;
    Ok(Status::Ok)
}
