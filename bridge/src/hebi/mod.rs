//! Safe, typed Rust over HEBI's C API (libhebi 2.x), loaded at run time with `libloading`: the
//! bridge builds and runs where libhebi is absent, and finds it from `--libhebi PATH`, then
//! `FOOTFALL_LIBHEBI`, then the system's loader ([`Hebi::load`]).
//!
//! What the bridge needs and nothing more: groups (from family + names, or HEBI's imitation group
//! for running without hardware), group commands (position, velocity, effort, position gains),
//! group feedback (position, velocity, effort, voltage, IMU), feedback frequency and command
//! lifetime. Fields are read and written through the library's direct field references
//! (`hebiCommandGetReference`), with the field-set bits taken from the library's own metadata.

mod ffi;

use std::ffi::{c_char, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use ffi::{Api, HighResAngle, MessageRef, Metadata, Ptr};

/// The environment variable naming libhebi when `--libhebi` is not given.
pub const LIBHEBI_ENV: &str = "FOOTFALL_LIBHEBI";
/// The name the system's loader is asked for last.
pub const LIBHEBI_SYSTEM_NAME: &str = "libhebi.so.2";

/// What went wrong talking to libhebi.
#[derive(Debug, thiserror::Error)]
pub enum HebiError {
    #[error("cannot load libhebi from {from}")]
    Load {
        from: String,
        #[source]
        source: libloading::Error,
    },
    #[error("{path} is not a usable libhebi: symbol {symbol} is missing")]
    Symbol {
        path: String,
        symbol: &'static str,
        #[source]
        source: libloading::Error,
    },
    #[error("{path} is libhebi {major}.{minor}.{revision}; the bridge needs libhebi 2.x")]
    Version {
        path: String,
        major: i32,
        minor: i32,
        revision: i32,
    },
    #[error("libhebi at {path} has an unexpected message layout: {what}")]
    Layout { path: String, what: String },
    #[error("{call} failed (status {status}): {message}")]
    Call {
        call: &'static str,
        status: i32,
        message: String,
    },
    #[error(
        "no HEBI group: after {timeout_ms} ms the lookup had not found {} (it saw {})",
        missing.join(", "),
        if seen.is_empty() { "no modules at all".to_string() } else { seen.join(", ") }
    )]
    ModulesNotFound {
        missing: Vec<String>,
        seen: Vec<String>,
        timeout_ms: i32,
    },
    #[error("{0}")]
    Argument(String),
}

/// Where the library came from, for messages.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum LibrarySource {
    /// `--libhebi PATH`.
    Flag(PathBuf),
    /// `FOOTFALL_LIBHEBI`.
    Env(PathBuf),
    /// The system's loader, asked for [`LIBHEBI_SYSTEM_NAME`].
    System,
}

impl LibrarySource {
    /// The flag if given, else the environment variable if set, else the system's loader.
    pub fn resolve(flag: Option<&Path>) -> LibrarySource {
        match (flag, std::env::var_os(LIBHEBI_ENV)) {
            (Some(p), _) => LibrarySource::Flag(p.to_path_buf()),
            (None, Some(p)) if !p.is_empty() => LibrarySource::Env(PathBuf::from(p)),
            _ => LibrarySource::System,
        }
    }

    fn describe(&self) -> String {
        match self {
            LibrarySource::Flag(p) => format!("--libhebi {}", p.display()),
            LibrarySource::Env(p) => format!("{LIBHEBI_ENV}={}", p.display()),
            LibrarySource::System => format!(
                "the system's loader ({LIBHEBI_SYSTEM_NAME}; give --libhebi PATH or set {LIBHEBI_ENV})"
            ),
        }
    }
}

struct Loaded {
    api: Api,
    command_meta: Metadata,
    feedback_meta: Metadata,
    path: String,
    version: (i32, i32, i32),
    // Declared last: dropped after `api`, whose function pointers point into it.
    _lib: libloading::Library,
}

// SAFETY: after loading, `Loaded` is immutable: a table of function pointers into the library and
// the library's static metadata (whose pointers point at the library's constant tables).
unsafe impl Send for Loaded {}
unsafe impl Sync for Loaded {}

impl Loaded {
    fn last_error(&self) -> String {
        // SAFETY: hebiGetLastError returns NULL or a NUL-terminated string owned by the library.
        let p = unsafe { (self.api.get_last_error)() };
        if p.is_null() {
            return "no message from libhebi".into();
        }
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }

    fn check(&self, call: &'static str, status: ffi::Status) -> Result<(), HebiError> {
        if status == ffi::STATUS_SUCCESS {
            Ok(())
        } else {
            Err(HebiError::Call {
                call,
                status,
                message: self.last_error(),
            })
        }
    }
}

/// A loaded libhebi. Cheap to clone; every object made from it keeps it loaded.
#[derive(Clone)]
pub struct Hebi {
    inner: Arc<Loaded>,
}

impl std::fmt::Debug for Hebi {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (a, b, c) = self.inner.version;
        write!(f, "Hebi({} {a}.{b}.{c})", self.inner.path)
    }
}

impl Hebi {
    /// Loads libhebi from `--libhebi` (`flag`), else `FOOTFALL_LIBHEBI`, else the system's loader.
    pub fn load(flag: Option<&Path>) -> Result<Hebi, HebiError> {
        Hebi::load_from(LibrarySource::resolve(flag))
    }

    /// Loads libhebi from `source` and checks it is a 2.x library with the expected layout.
    pub fn load_from(source: LibrarySource) -> Result<Hebi, HebiError> {
        let from = source.describe();
        let (lib, path) = match &source {
            LibrarySource::Flag(p) | LibrarySource::Env(p) => {
                // SAFETY: loading runs the library's initializers; libhebi's are benign.
                let lib = unsafe { libloading::Library::new(p) };
                (lib, p.display().to_string())
            }
            LibrarySource::System => (
                unsafe { libloading::Library::new(LIBHEBI_SYSTEM_NAME) },
                LIBHEBI_SYSTEM_NAME.to_string(),
            ),
        };
        let lib = lib.map_err(|source| HebiError::Load { from, source })?;
        // SAFETY: the symbols are cast to hebi.h's signatures; the version check below rejects
        // libraries of another major version before anything else is called.
        let api = unsafe { Api::resolve(&lib) }.map_err(|(symbol, source)| HebiError::Symbol {
            path: path.clone(),
            symbol,
            source,
        })?;
        let (mut major, mut minor, mut revision) = (0, 0, 0);
        unsafe { (api.get_library_version)(&mut major, &mut minor, &mut revision) };
        if major != 2 {
            return Err(HebiError::Version {
                path,
                major,
                minor,
                revision,
            });
        }
        let mut command_meta = Metadata::default();
        let mut feedback_meta = Metadata::default();
        unsafe {
            (api.command_get_metadata)(&mut command_meta);
            (api.feedback_get_metadata)(&mut feedback_meta);
        }
        let loaded = Loaded {
            api,
            command_meta,
            feedback_meta,
            path,
            version: (major, minor, revision),
            _lib: lib,
        };
        loaded.check_layout()?;
        Ok(Hebi {
            inner: Arc::new(loaded),
        })
    }

    /// The library's version, `(major, minor, revision)`.
    pub fn version(&self) -> (i32, i32, i32) {
        self.inner.version
    }

    /// Where the library was loaded from.
    pub fn path(&self) -> &str {
        &self.inner.path
    }

    /// HEBI's imitation group of `modules` modules: commands come back as feedback, with no
    /// dynamics, and feedback requests never block (the caller paces its loop).
    pub fn imitation_group(&self, modules: usize) -> Result<Group, HebiError> {
        if modules == 0 {
            return Err(HebiError::Argument(
                "an imitation group needs at least one module".into(),
            ));
        }
        let ptr = unsafe { (self.inner.api.group_create_imitation)(modules) };
        self.group(ptr, None, "hebiGroupCreateImitation")
    }

    /// The group of modules `names` in `family` (one family for all, or one per name), waiting up
    /// to `timeout` for the lookup to find them. The error names the modules it did not find.
    pub fn group_from_names(
        &self,
        families: &[&str],
        names: &[&str],
        timeout: Duration,
    ) -> Result<Group, HebiError> {
        if names.is_empty() || !(families.len() == 1 || families.len() == names.len()) {
            return Err(HebiError::Argument(format!(
                "a group needs at least one module name and one family or one per name (got {} families for {} names)",
                families.len(),
                names.len()
            )));
        }
        let cstrings = |v: &[&str]| -> Result<Vec<CString>, HebiError> {
            v.iter()
                .map(|s| {
                    CString::new(*s).map_err(|_| {
                        HebiError::Argument(format!("module name or family {s:?} holds a NUL byte"))
                    })
                })
                .collect()
        };
        let fams = cstrings(families)?;
        let nams = cstrings(names)?;
        let fam_ptrs: Vec<*const c_char> = fams.iter().map(|c| c.as_ptr()).collect();
        let name_ptrs: Vec<*const c_char> = nams.iter().map(|c| c.as_ptr()).collect();
        let timeout_ms = i32::try_from(timeout.as_millis()).unwrap_or(i32::MAX);
        let api = &self.inner.api;
        let lookup = unsafe { (api.lookup_create)(std::ptr::null(), 0) };
        if lookup.is_null() {
            return Err(HebiError::Call {
                call: "hebiLookupCreate",
                status: -1,
                message: self.inner.last_error(),
            });
        }
        let lookup = Lookup {
            hebi: self.clone(),
            ptr: lookup,
        };
        let ptr = unsafe {
            (api.group_create_from_names)(
                lookup.ptr,
                fam_ptrs.as_ptr(),
                fam_ptrs.len(),
                name_ptrs.as_ptr(),
                name_ptrs.len(),
                timeout_ms,
            )
        };
        if ptr.is_null() {
            let seen = lookup.entries();
            let missing = names
                .iter()
                .enumerate()
                .map(|(i, n)| {
                    format!(
                        "{}/{}",
                        families[if families.len() == 1 { 0 } else { i }],
                        n
                    )
                })
                .filter(|m| !seen.contains(m))
                .collect();
            return Err(HebiError::ModulesNotFound {
                missing,
                seen,
                timeout_ms,
            });
        }
        self.group(ptr, Some(lookup), "hebiGroupCreateFromNames")
    }

    fn group(
        &self,
        ptr: Ptr,
        lookup: Option<Lookup>,
        call: &'static str,
    ) -> Result<Group, HebiError> {
        if ptr.is_null() {
            return Err(HebiError::Call {
                call,
                status: -1,
                message: self.inner.last_error(),
            });
        }
        let size = unsafe { (self.inner.api.group_size)(ptr) };
        Ok(Group {
            hebi: self.clone(),
            ptr,
            size,
            _lookup: lookup,
        })
    }

    /// A command for a group of `modules` modules, every field unset.
    pub fn command(&self, modules: usize) -> GroupCommand {
        let ptr = unsafe { (self.inner.api.group_command_create)(modules) };
        GroupCommand {
            hebi: self.clone(),
            ptr,
            size: modules,
        }
    }

    /// A feedback buffer for a group of `modules` modules.
    pub fn feedback(&self, modules: usize) -> GroupFeedback {
        let ptr = unsafe { (self.inner.api.group_feedback_create)(modules) };
        GroupFeedback {
            hebi: self.clone(),
            ptr,
            size: modules,
        }
    }
}

impl Loaded {
    /// The field indices in [`ffi`] must exist in this library's messages.
    fn check_layout(&self) -> Result<(), HebiError> {
        let need = |meta: &Metadata, kind: usize, index: u32, what: &str| {
            if index < meta.counts[kind] {
                Ok(())
            } else {
                Err(HebiError::Layout {
                    path: self.path.clone(),
                    what: format!("{what} field {index} of {} ", meta.counts[kind]),
                })
            }
        };
        let (c, f) = (&self.command_meta, &self.feedback_meta);
        need(c, ffi::FLOAT, ffi::command::POSITION_KD, "command float")?;
        need(
            c,
            ffi::HIGH_RES_ANGLE,
            ffi::command::POSITION,
            "command position",
        )?;
        need(f, ffi::FLOAT, ffi::feedback::EFFORT, "feedback float")?;
        need(
            f,
            ffi::HIGH_RES_ANGLE,
            ffi::feedback::POSITION,
            "feedback position",
        )?;
        need(f, ffi::VECTOR3F, ffi::feedback::GYRO, "feedback vector")?;
        need(
            f,
            ffi::QUATERNIONF,
            ffi::feedback::ORIENTATION,
            "feedback quaternion",
        )?;
        need(
            f,
            ffi::UINT64,
            ffi::feedback::RECEIVE_TIME_US,
            "feedback u64",
        )
    }
}

struct Lookup {
    hebi: Hebi,
    ptr: Ptr,
}

impl Lookup {
    /// `family/name` of every module the lookup has seen.
    fn entries(&self) -> Vec<String> {
        let api = &self.hebi.inner.api;
        let list = unsafe { (api.lookup_entry_list_create)(self.ptr) };
        if list.is_null() {
            return Vec::new();
        }
        let read = |f: unsafe extern "C" fn(Ptr, usize, *mut c_char, *mut usize) -> ffi::Status,
                    i: usize| {
            let mut buf = [0 as c_char; 256];
            let mut len = buf.len();
            let status = unsafe { f(list, i, buf.as_mut_ptr(), &mut len) };
            if status == ffi::STATUS_SUCCESS {
                unsafe { CStr::from_ptr(buf.as_ptr()) }
                    .to_string_lossy()
                    .into_owned()
            } else {
                "?".into()
            }
        };
        let n = unsafe { (api.lookup_entry_list_size)(list) };
        let out = (0..n)
            .map(|i| {
                format!(
                    "{}/{}",
                    read(api.lookup_entry_list_family, i),
                    read(api.lookup_entry_list_name, i)
                )
            })
            .collect();
        unsafe { (api.lookup_entry_list_release)(list) };
        out
    }
}

impl Drop for Lookup {
    fn drop(&mut self) {
        unsafe { (self.hebi.inner.api.lookup_release)(self.ptr) }
    }
}

/// A group of modules commanded and read together.
pub struct Group {
    hebi: Hebi,
    ptr: Ptr,
    size: usize,
    // Released after the group.
    _lookup: Option<Lookup>,
}

// SAFETY: libhebi's group handle may be used from any one thread at a time; `Group` is not Sync.
unsafe impl Send for Group {}

impl Drop for Group {
    fn drop(&mut self) {
        unsafe { (self.hebi.inner.api.group_release)(self.ptr) }
    }
}

impl Group {
    /// The number of modules.
    pub fn size(&self) -> usize {
        self.size
    }

    /// A command for this group's modules, every field unset.
    pub fn command(&self) -> GroupCommand {
        self.hebi.command(self.size)
    }

    /// A feedback buffer for this group's modules.
    pub fn feedback(&self) -> GroupFeedback {
        self.hebi.feedback(self.size)
    }

    /// Sets how long each module keeps acting on a command before it stops on its own (so the
    /// modules stop if this process dies). libhebi accepts 0 (off) to 5000 ms.
    pub fn set_command_lifetime(&self, lifetime: Duration) -> Result<(), HebiError> {
        let ms = i32::try_from(lifetime.as_millis()).unwrap_or(i32::MAX);
        let status = unsafe { (self.hebi.inner.api.group_set_command_lifetime)(self.ptr, ms) };
        self.hebi
            .inner
            .check("hebiGroupSetCommandLifetime", status)
            .map_err(|e| match e {
                HebiError::Call { status, .. } => HebiError::Call {
                    call: "hebiGroupSetCommandLifetime",
                    status,
                    message: format!(
                        "a command lifetime of {ms} ms was refused (libhebi takes 0-5000 ms)"
                    ),
                },
                other => other,
            })
    }

    /// The command lifetime in milliseconds (0: off).
    pub fn command_lifetime_ms(&self) -> i32 {
        unsafe { (self.hebi.inner.api.group_get_command_lifetime)(self.ptr) }
    }

    /// Sets the rate at which the modules send feedback.
    pub fn set_feedback_frequency_hz(&self, hz: f32) -> Result<(), HebiError> {
        let status = unsafe { (self.hebi.inner.api.group_set_feedback_frequency_hz)(self.ptr, hz) };
        self.hebi
            .inner
            .check("hebiGroupSetFeedbackFrequencyHz", status)
    }

    /// The feedback rate.
    pub fn feedback_frequency_hz(&self) -> f32 {
        unsafe { (self.hebi.inner.api.group_get_feedback_frequency_hz)(self.ptr) }
    }

    /// Sends `command` to every module (no acknowledgement).
    pub fn send(&self, command: &GroupCommand) -> Result<(), HebiError> {
        self.same_size(command.size, "command")?;
        let status = unsafe { (self.hebi.inner.api.group_send_command)(self.ptr, command.ptr) };
        self.hebi.inner.check("hebiGroupSendCommand", status)
    }

    /// Asks every module for feedback once.
    pub fn request_feedback(&self) -> Result<(), HebiError> {
        let status = unsafe { (self.hebi.inner.api.group_send_feedback_request)(self.ptr) };
        self.hebi
            .inner
            .check("hebiGroupSendFeedbackRequest", status)
    }

    /// Waits up to `timeout` for the next feedback into `feedback`: `Ok(false)` if none came.
    pub fn next_feedback(
        &self,
        feedback: &mut GroupFeedback,
        timeout: Duration,
    ) -> Result<bool, HebiError> {
        self.same_size(feedback.size, "feedback")?;
        let ms = i32::try_from(timeout.as_millis()).unwrap_or(i32::MAX);
        let status =
            unsafe { (self.hebi.inner.api.group_get_next_feedback)(self.ptr, feedback.ptr, ms) };
        Ok(status == ffi::STATUS_SUCCESS)
    }

    fn same_size(&self, n: usize, what: &str) -> Result<(), HebiError> {
        if n == self.size {
            Ok(())
        } else {
            Err(HebiError::Argument(format!(
                "a {what} for {n} modules used with a group of {}",
                self.size
            )))
        }
    }
}

/// One module's command: a field left `None` is not sent.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModuleCommand {
    /// Output position, rad.
    pub position: Option<f64>,
    /// Output velocity, rad/s.
    pub velocity: Option<f32>,
    /// Output effort, N·m.
    pub effort: Option<f32>,
    /// The module's position-loop proportional gain.
    pub position_kp: Option<f32>,
    /// The module's position-loop derivative gain.
    pub position_kd: Option<f32>,
}

/// A command for every module of a group.
pub struct GroupCommand {
    hebi: Hebi,
    ptr: Ptr,
    size: usize,
}

// SAFETY: as `Group`.
unsafe impl Send for GroupCommand {}

impl Drop for GroupCommand {
    fn drop(&mut self) {
        unsafe { (self.hebi.inner.api.group_command_release)(self.ptr) }
    }
}

impl GroupCommand {
    /// The number of modules.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Unsets every field of every module.
    pub fn clear(&mut self) {
        unsafe { (self.hebi.inner.api.group_command_clear)(self.ptr) }
    }

    /// Writes module `i`'s command: its `Some` fields are set, its `None` fields unset.
    pub fn set(&mut self, i: usize, command: &ModuleCommand) -> Result<(), HebiError> {
        if i >= self.size {
            return Err(HebiError::Argument(format!(
                "module {i} of a command for {} modules",
                self.size
            )));
        }
        let inner = &self.hebi.inner;
        let meta = &inner.command_meta;
        let module = unsafe { (inner.api.group_command_module)(self.ptr, i) };
        let mut r = MessageRef::default();
        unsafe { (inner.api.command_get_reference)(module, &mut r) };
        let float_bit = |index: u32| meta.bit_offsets[ffi::FLOAT] + index;
        let floats = [
            (ffi::command::VELOCITY, command.velocity),
            (ffi::command::EFFORT, command.effort),
            (ffi::command::POSITION_KP, command.position_kp),
            (ffi::command::POSITION_KD, command.position_kd),
        ];
        // SAFETY: the indices were checked against this library's metadata at load time, and the
        // reference points into this module's live message.
        unsafe {
            for (index, value) in floats {
                if let Some(v) = value {
                    *r.float_fields.add(index as usize) = v;
                }
                ffi::set_bit(r.message_bitfield, float_bit(index), value.is_some());
            }
            let index = ffi::command::POSITION;
            if let Some(p) = command.position {
                *r.high_res_angle_fields.add(index as usize) = to_high_res(p);
            }
            ffi::set_bit(
                r.message_bitfield,
                meta.bit_offsets[ffi::HIGH_RES_ANGLE] + index,
                command.position.is_some(),
            );
        }
        Ok(())
    }
}

/// One module's feedback: `None` where the module did not report the field.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModuleFeedback {
    /// Output position, rad.
    pub position: Option<f64>,
    /// Output velocity, rad/s.
    pub velocity: Option<f32>,
    /// Output effort, N·m.
    pub effort: Option<f32>,
    /// Supply voltage, V.
    pub voltage: Option<f32>,
    /// IMU accelerometer, m/s², module frame.
    pub accelerometer: Option<[f32; 3]>,
    /// IMU gyro, rad/s, module frame.
    pub gyro: Option<[f32; 3]>,
    /// Orientation estimate (w, x, y, z).
    pub orientation: Option<[f32; 4]>,
    /// When the host received this feedback, µs.
    pub receive_time_us: Option<u64>,
}

/// Feedback from every module of a group.
pub struct GroupFeedback {
    hebi: Hebi,
    ptr: Ptr,
    size: usize,
}

// SAFETY: as `Group`.
unsafe impl Send for GroupFeedback {}

impl Drop for GroupFeedback {
    fn drop(&mut self) {
        unsafe { (self.hebi.inner.api.group_feedback_release)(self.ptr) }
    }
}

impl GroupFeedback {
    /// The number of modules.
    pub fn size(&self) -> usize {
        self.size
    }

    /// Module `i`'s feedback, or `None` past the end.
    pub fn module(&self, i: usize) -> Option<ModuleFeedback> {
        if i >= self.size {
            return None;
        }
        let inner = &self.hebi.inner;
        let meta = &inner.feedback_meta;
        let module = unsafe { (inner.api.group_feedback_module)(self.ptr, i) };
        let mut r = MessageRef::default();
        unsafe { (inner.api.feedback_get_reference)(module, &mut r) };
        let has = |kind: usize, index: u32| unsafe {
            ffi::bit(r.message_bitfield, meta.bit_offsets[kind] + index)
        };
        // SAFETY: indices checked at load time; the reference points into this live message.
        unsafe {
            let float =
                |index: u32| has(ffi::FLOAT, index).then(|| *r.float_fields.add(index as usize));
            let v3 = |index: u32| {
                has(ffi::VECTOR3F, index).then(|| {
                    let v = *r.vector3f_fields.add(index as usize);
                    [v.x, v.y, v.z]
                })
            };
            use ffi::feedback as fb;
            Some(ModuleFeedback {
                position: has(ffi::HIGH_RES_ANGLE, fb::POSITION)
                    .then(|| from_high_res(*r.high_res_angle_fields.add(fb::POSITION as usize))),
                velocity: float(fb::VELOCITY),
                effort: float(fb::EFFORT),
                voltage: float(fb::VOLTAGE),
                accelerometer: v3(fb::ACCELEROMETER),
                gyro: v3(fb::GYRO),
                orientation: has(ffi::QUATERNIONF, fb::ORIENTATION).then(|| {
                    let q = *r.quaternionf_fields.add(fb::ORIENTATION as usize);
                    [q.w, q.x, q.y, q.z]
                }),
                receive_time_us: has(ffi::UINT64, fb::RECEIVE_TIME_US)
                    .then(|| *r.uint64_fields.add(fb::RECEIVE_TIME_US as usize)),
            })
        }
    }
}

impl GroupFeedback {
    /// Module `module`'s IO pin `pin` (from 1) of bank `bank` (`'a'`–`'f'`), as a number (an
    /// integer pin reads as its value); `Ok(None)` if the module did not report it.
    pub fn io_pin(&self, module: usize, bank: char, pin: usize) -> Result<Option<f64>, HebiError> {
        let inner = &self.hebi.inner;
        let meta = &inner.feedback_meta;
        let banks = meta.counts[ffi::IO] as usize;
        let b = (bank as usize).wrapping_sub('a' as usize);
        if module >= self.size || b >= banks || meta.io_field_sizes.is_null() {
            return Err(HebiError::Argument(format!(
                "IO bank {bank:?} of module {module}: a group of {} modules has banks a-{}",
                self.size,
                (b'a' + banks.saturating_sub(1) as u8) as char
            )));
        }
        // SAFETY: `b` < the library's bank count, so both metadata tables hold entry `b`.
        let (size, offset) = unsafe {
            (
                *meta.io_field_sizes.add(b) as usize,
                *meta.io_relative_offsets.add(b) as usize,
            )
        };
        if pin == 0 || pin > size {
            return Err(HebiError::Argument(format!(
                "IO pin {pin} of bank {bank}: the bank has pins 1-{size}"
            )));
        }
        let index = offset + pin - 1;
        let m = unsafe { (inner.api.group_feedback_module)(self.ptr, module) };
        let mut r = MessageRef::default();
        unsafe { (inner.api.feedback_get_reference)(m, &mut r) };
        // SAFETY: `index` lies inside this library's IO block of the live message.
        unsafe {
            if !ffi::bit(r.message_bitfield, meta.bit_offsets[ffi::IO] + index as u32) {
                return Ok(None);
            }
            let field = *r.io_fields.add(index);
            Ok(match field.stored_type {
                ffi::IO_PIN_INTEGER => Some(field.value.int as f64),
                ffi::IO_PIN_FLOAT => Some(field.value.float as f64),
                _ => None,
            })
        }
    }
}

const TAU: f64 = std::f64::consts::TAU;

/// An angle as whole revolutions and a remainder in [-π, π], so that large angles keep the
/// f32 offset's precision.
fn to_high_res(angle: f64) -> HighResAngle {
    let revolutions = (angle / TAU).round();
    HighResAngle {
        revolutions: revolutions as i64,
        offset: (angle - revolutions * TAU) as f32,
    }
}

fn from_high_res(a: HighResAngle) -> f64 {
    a.revolutions as f64 * TAU + a.offset as f64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn high_res_angles_round_trip_to_f32_precision_at_any_number_of_turns() {
        for angle in [
            0.0,
            1.234,
            -3.0,
            std::f64::consts::PI,
            100.0 * TAU + 0.5,
            -1e4,
        ] {
            let back = from_high_res(to_high_res(angle));
            assert!((back - angle).abs() < 1e-6, "{angle} -> {back}");
            assert!(to_high_res(angle).offset.abs() <= std::f32::consts::PI + 1e-6);
        }
    }

    #[test]
    fn a_missing_library_is_named_with_where_it_was_looked_for() {
        let err =
            Hebi::load_from(LibrarySource::Flag("/nonexistent/libhebi.so.2".into())).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("--libhebi /nonexistent/libhebi.so.2"), "{msg}");
    }

    #[test]
    fn the_flag_wins_over_the_environment() {
        assert_eq!(
            LibrarySource::resolve(Some(Path::new("/a/libhebi.so"))),
            LibrarySource::Flag("/a/libhebi.so".into())
        );
    }
}
