//! `export_fmi2!` in a crate of the workspace: the emitted functions compile under the workspace's
//! lints, and the C boundary answers a NULL component and a NULL callback structure without a crash.

// The test calls the emitted `extern "C"` functions as an importer would, which needs `unsafe`.
#![allow(unsafe_code)]

use mechgen_fmi::types::Status;

mechgen_fmi::export_fmi2!(
    mechgen_generated::mcpherson_paper::Params<f64>,
    mechgen_fmi::Config { kinds: mechgen_fmi::Kinds::Both, step: 1e-3 }
);

unsafe extern "C" {
    fn fmi2GetVersion() -> *const core::ffi::c_char;
    fn fmi2GetReal(c: *mut core::ffi::c_void, vr: *const u32, nvr: usize, value: *mut f64) -> core::ffi::c_int;
    fn fmi2Instantiate(
        name: *const core::ffi::c_char,
        kind: core::ffi::c_int,
        guid: *const core::ffi::c_char,
        resources: *const core::ffi::c_char,
        functions: *const mechgen_fmi::types::CallbackFunctions,
        visible: core::ffi::c_int,
        logging_on: core::ffi::c_int,
    ) -> *mut core::ffi::c_void;
}

#[test]
fn the_exported_functions_answer_without_crashing() {
    // SAFETY: `fmi2GetVersion` returns a static NUL-terminated string.
    let version = unsafe { core::ffi::CStr::from_ptr(fmi2GetVersion()) };
    assert_eq!(version.to_str(), Ok("2.0"));
    let mut value = 0.0;
    // SAFETY: a NULL component is refused before anything is read; the arrays are valid.
    let status = unsafe { fmi2GetReal(core::ptr::null_mut(), &1, 1, &mut value) };
    assert_eq!(status, Status::Error.code());
    // SAFETY: NULL callbacks are refused; the strings are static and NUL-terminated.
    let c = unsafe { fmi2Instantiate(c"a".as_ptr(), 1, c"{}".as_ptr(), c"".as_ptr(), core::ptr::null(), 0, 0) };
    assert!(c.is_null());
}
