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

/// The FMU-state functions of both ABIs over an instance: a state is a boxed [`Saved`](crate::instance::Saved),
/// handed to the master as an opaque pointer and reused when it passes one back. `call` names
/// the function in messages.
pub mod state {
    use std::ffi::c_void;

    use super::{slice, slice_mut};
    use crate::instance::{Instance, Saved, Status};

    fn refuse(i: &mut Instance, msg: &str) -> Status {
        i.log(Status::Error, "logStatusError", msg);
        Status::Error
    }

    /// Get{FMU}State: saves the instance into `*state` (a new box, or the one it holds).
    ///
    /// # Safety
    /// `state` is null or writable; a non-null `*state` was made by these functions.
    pub unsafe fn get(i: &mut Instance, call: &str, state: *mut *mut c_void) -> Status {
        if state.is_null() {
            return refuse(i, &format!("{call}: null state pointer"));
        }
        let saved = i.save();
        // SAFETY: writable, and a non-null *state is one of our boxes (the contract above).
        unsafe {
            match (*state as *mut Saved).as_mut() {
                Some(s) => *s = saved,
                None => *state = Box::into_raw(Box::new(saved)) as *mut c_void,
            }
        }
        Status::Ok
    }

    /// Set{FMU}State: restores `state` (checked whole before anything is applied).
    ///
    /// # Safety
    /// A non-null `state` was made by these functions and not freed.
    pub unsafe fn set(i: &mut Instance, call: &str, state: *mut c_void) -> Status {
        // SAFETY: by the contract above.
        match unsafe { (state as *const Saved).as_ref() } {
            Some(s) => i.restore(s),
            None => refuse(i, &format!("{call}: null state")),
        }
    }

    /// Free{FMU}State: frees `*state` and nulls it (nothing for a null one).
    ///
    /// # Safety
    /// `state` is null or points to null or to a state made by these functions.
    pub unsafe fn free(state: *mut *mut c_void) -> Status {
        // SAFETY: by the contract above; the box is freed once and its pointer nulled.
        unsafe {
            if !state.is_null() && !(*state).is_null() {
                drop(Box::from_raw(*state as *mut Saved));
                *state = std::ptr::null_mut();
            }
        }
        Status::Ok
    }

    /// SerializedFMUStateSize: the serialized size of `state` into `*size`.
    ///
    /// # Safety
    /// `state` as for [`set`]; `size` null or writable.
    pub unsafe fn size(
        i: &mut Instance,
        call: &str,
        state: *mut c_void,
        size: *mut usize,
    ) -> Status {
        // SAFETY: by the contract above.
        match unsafe { ((state as *const Saved).as_ref(), size.as_mut()) } {
            (Some(s), Some(out)) => {
                *out = s.to_bytes().len();
                Status::Ok
            }
            _ => refuse(i, &format!("{call}: null state or size")),
        }
    }

    /// Serialize{FMU}State: `state` into the `len` bytes at `bytes`, which must be exactly its
    /// serialized size.
    ///
    /// # Safety
    /// `state` as for [`set`]; `bytes` null or writable for `len` bytes.
    pub unsafe fn serialize(
        i: &mut Instance,
        call: &str,
        state: *mut c_void,
        bytes: *mut u8,
        len: usize,
    ) -> Status {
        // SAFETY: by the contract above.
        let Some(s) = (unsafe { (state as *const Saved).as_ref() }) else {
            return refuse(i, &format!("{call}: null state"));
        };
        let data = s.to_bytes();
        // SAFETY: by the contract above.
        match unsafe { slice_mut(bytes, len) } {
            Some(out) if out.len() == data.len() => {
                out.copy_from_slice(&data);
                Status::Ok
            }
            _ => refuse(
                i,
                &format!(
                    "{call}: buffer of {len} bytes, the state needs {}",
                    data.len()
                ),
            ),
        }
    }

    /// DeSerialize{FMU}State: the `len` bytes at `bytes` as a state of this instance's FMU
    /// into `*state` (checked whole; nothing is written when refused).
    ///
    /// # Safety
    /// `bytes` null or readable for `len` bytes; `state` as for [`get`].
    pub unsafe fn deserialize(
        i: &mut Instance,
        call: &str,
        bytes: *const u8,
        len: usize,
        state: *mut *mut c_void,
    ) -> Status {
        // SAFETY: by the contract above.
        let (Some(data), false) = (unsafe { slice(bytes, len) }, state.is_null()) else {
            return refuse(i, &format!("{call}: null bytes or state"));
        };
        match Saved::from_bytes_for(data, &i.spec()) {
            // SAFETY: writable, and a non-null *state is one of our boxes.
            Ok(saved) => unsafe {
                match (*state as *mut Saved).as_mut() {
                    Some(s) => *s = saved,
                    None => *state = Box::into_raw(Box::new(saved)) as *mut c_void,
                }
                Status::Ok
            },
            Err(e) => refuse(i, &format!("{call}: {e}")),
        }
    }
}
