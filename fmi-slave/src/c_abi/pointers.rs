//! Helpers of the exported C functions: the registry of live instances (so a NULL, freed or
//! foreign instance pointer is refused instead of dereferenced), FMI arrays and strings as Rust
//! slices and strings.

use std::collections::HashSet;
use std::ffi::{CStr, c_char};
use std::sync::{LazyLock, Mutex, MutexGuard};

static INSTANCES: LazyLock<Mutex<HashSet<usize>>> = LazyLock::new(|| Mutex::new(HashSet::new()));

/// The addresses of the live instances of this library (the one piece of global state).
pub fn registry() -> MutexGuard<'static, HashSet<usize>> {
    INSTANCES
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A slice from an FMI array argument; `None` when a non-empty array is NULL.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` valid elements for the returned lifetime.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if ptr.is_null() {
        None
    } else {
        // SAFETY: the importer promises `n` valid elements behind a non-NULL pointer.
        Some(unsafe { std::slice::from_raw_parts(ptr, n) })
    }
}

/// As [`slice`], mutable.
///
/// # Safety
/// As [`slice`], and nothing else may reference the elements during the call.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if ptr.is_null() {
        None
    } else {
        // SAFETY: as for `slice`, and the importer owns no other reference during the call.
        Some(unsafe { std::slice::from_raw_parts_mut(ptr, n) })
    }
}

/// An `fmi2String`/`fmi3String` as a Rust string (lossy UTF-8); `None` for NULL.
///
/// # Safety
/// A non-NULL `s` must be a NUL-terminated C string.
pub unsafe fn c_str(s: *const c_char) -> Option<String> {
    if s.is_null() {
        None
    } else {
        // SAFETY: a non-NULL FMI string is a NUL-terminated C string by the standard.
        Some(unsafe { CStr::from_ptr(s) }.to_string_lossy().into_owned())
    }
}
