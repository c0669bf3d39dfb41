//! Helpers of the C ABIs (FMI 2.0 here, FMI 3.0 in gearphase-fmu3): a panic boundary, and
//! slices and strings from C pointers checked for null.

use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

/// Runs `f`, turning a panic into `on_panic`.
pub fn guard<T>(on_panic: T, f: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(f)).unwrap_or(on_panic)
}

/// A slice from a C array, or None when the pointer is null but the length is not zero.
///
/// # Safety
/// A non-null `p` must point to `n` readable elements.
pub unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: non-null and, by the caller's contract, valid for n elements.
        Some(unsafe { std::slice::from_raw_parts(p, n) })
    }
}

/// As [`slice()`], mutable.
///
/// # Safety
/// A non-null `p` must point to `n` writable elements.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        Some(&mut [])
    } else if p.is_null() {
        None
    } else {
        // SAFETY: non-null and, by the caller's contract, valid for n elements.
        Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
    }
}

/// A Rust string from a C string (lossy), or None for null.
///
/// # Safety
/// A non-null `p` must point to a NUL-terminated string.
pub unsafe fn string(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-null and NUL-terminated by the caller's contract.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}
