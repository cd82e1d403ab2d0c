//! Pieces of the C API that both FMI versions share word for word: the bodies of the typed
//! getters and setters, and the FMU state pointer functions.

use std::ffi::c_void;
use std::ptr;

use super::state::{Snapshot, SERIALIZED_SIZE};
use super::{refuse, slice, slice_mut, Failure, Instance, Outcome, Status};
use crate::variables::VarType;

// The bodies of the typed getters and setters: FMI 2 Real is FMI 3 Float64, Integer is Int32, and
// a Boolean is an fmi2Boolean int or an fmi3Boolean read as a byte.

pub fn get_real(inst: &mut Instance, vrs: &[u32], out: &mut [f64]) -> Outcome {
    inst.get(vrs, VarType::Real, |i, x| out[i] = x)
}

pub fn get_integer(inst: &mut Instance, vrs: &[u32], out: &mut [i32]) -> Outcome {
    inst.get(vrs, VarType::Integer, |i, x| out[i] = x as i32)
}

pub fn get_boolean<B: From<bool>>(inst: &mut Instance, vrs: &[u32], out: &mut [B]) -> Outcome {
    inst.get(vrs, VarType::Boolean, |i, x| out[i] = B::from(x != 0.0))
}

pub fn set_real(inst: &mut Instance, vrs: &[u32], values: &[f64]) -> Outcome {
    inst.set(vrs, VarType::Real, |i| values[i])
}

pub fn set_integer(inst: &mut Instance, vrs: &[u32], values: &[i32]) -> Outcome {
    inst.set(vrs, VarType::Integer, |i| f64::from(values[i]))
}

/// Any nonzero C boolean is true.
pub fn set_boolean<B: Copy + PartialEq + Default>(
    inst: &mut Instance,
    vrs: &[u32],
    values: &[B],
) -> Outcome {
    inst.set(vrs, VarType::Boolean, |i| {
        f64::from(u8::from(values[i] != B::default()))
    })
}

/// The body of a getter or setter of a type this FMU has no variables of: every value reference
/// is refused (unknown, or of another type); none is OK.
pub fn no_variables_of<V>(
    type_name: &str,
) -> impl FnOnce(&mut Instance, &[u32], V) -> Outcome + '_ {
    move |inst, vrs, _| inst.no_such_type(vrs, type_name)
}

/// The snapshot behind an `FMUstate` pointer.
///
/// # Safety
/// Pointer arguments as the FMI standard defines them.
pub unsafe fn snapshot<'a>(state: *mut c_void) -> Result<&'a mut Snapshot, Failure> {
    match (state as *mut Snapshot).as_mut() {
        Some(s) if s.is_live() => Ok(s),
        Some(_) => refuse("the FMU state pointer does not point to a live FMU state of this FMU"),
        None => refuse("the FMU state pointer is NULL"),
    }
}

/// `GetFMUState` (a non-NULL `*state` is a previous state to reuse).
///
/// # Safety
/// Pointer arguments as the FMI standard defines them.
pub unsafe fn get_fmu_state(
    inst: &mut Instance,
    state: *mut *mut c_void,
) -> Result<Status, Failure> {
    let Some(slot) = state.as_mut() else {
        return refuse("the FMU state argument is NULL");
    };
    let now = inst.snapshot();
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(now)).cast();
    } else {
        *snapshot(*slot)? = now;
    }
    Ok(Status::Ok)
}

/// `FreeFMUState` (NULL is fine), sets `*state` to NULL.
///
/// # Safety
/// Pointer arguments as the FMI standard defines them.
pub unsafe fn free_fmu_state(state: *mut *mut c_void) -> Result<Status, Failure> {
    let Some(slot) = state.as_mut() else {
        return Ok(Status::Ok);
    };
    if !slot.is_null() {
        let s = snapshot(*slot)?;
        s.kill();
        drop(Box::from_raw(s as *mut Snapshot));
        *slot = ptr::null_mut();
    }
    Ok(Status::Ok)
}

/// Writes the serialized state into a buffer of `size` bytes.
///
/// # Safety
/// Pointer arguments as the FMI standard defines them.
pub unsafe fn serialize_fmu_state(
    state: *mut c_void,
    bytes: *mut u8,
    size: usize,
) -> Result<Status, Failure> {
    let s = snapshot(state)?;
    if size < SERIALIZED_SIZE {
        return refuse(format!(
            "the buffer has {size} bytes; the serialized FMU state needs {SERIALIZED_SIZE}"
        ));
    }
    let out = slice_mut(bytes, SERIALIZED_SIZE, "serializedState")?;
    out.copy_from_slice(&s.serialize());
    Ok(Status::Ok)
}

/// A new FMU state from serialized bytes.
///
/// # Safety
/// Pointer arguments as the FMI standard defines them.
pub unsafe fn deserialize_fmu_state(
    bytes: *const u8,
    size: usize,
    state: *mut *mut c_void,
) -> Result<Status, Failure> {
    let data = slice(bytes, size, "serializedState")?;
    let Some(slot) = state.as_mut() else {
        return refuse("the FMU state argument is NULL");
    };
    let s = Snapshot::deserialize(data)
        .map_err(|e| Failure::Refused(format!("bad serialized FMU state: {e}")))?;
    *slot = Box::into_raw(Box::new(s)).cast();
    Ok(Status::Ok)
}
