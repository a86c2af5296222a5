//! The part of HEBI's C API (`hebi.h`, libhebi 2.x) the bridge uses, resolved from a library
//! loaded at run time. Layouts and field indices follow libhebi 2.27.0, measured in
//! `../shared/hebi-c-api.md`; the field-set bits are read from the library's own metadata, so
//! only the field *indices* below are assumed.

use std::ffi::{c_char, c_void};

/// `HebiStatusCode`.
pub type Status = i32;
pub const STATUS_SUCCESS: Status = 0;

/// `HebiHighResAngleStruct`: an angle as whole revolutions plus an offset in radians.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct HighResAngle {
    pub revolutions: i64,
    pub offset: f32,
}

/// `HebiVector3f`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct Vector3f {
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

/// `HebiQuaternionf` (w first).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default)]
pub struct Quaternionf {
    pub w: f32,
    pub x: f32,
    pub y: f32,
    pub z: f32,
}

/// `HebiIoBankPinStruct`: an int or a float, tagged.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct IoBankPin {
    pub value: IoValue,
    pub stored_type: i32,
}

#[repr(C)]
#[derive(Clone, Copy)]
pub union IoValue {
    pub int: i64,
    pub float: f32,
}

/// `HebiCommandRef` / `HebiFeedbackRef`: pointers into one message's field arrays.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct MessageRef {
    pub message_bitfield: *mut i32,
    pub float_fields: *mut f32,
    pub high_res_angle_fields: *mut HighResAngle,
    pub vector3f_fields: *mut Vector3f,
    pub quaternionf_fields: *mut Quaternionf,
    pub uint64_fields: *mut u64,
    pub enum_fields: *mut i32,
    pub bool_fields: *mut bool,
    pub numbered_float_fields: *mut f32,
    pub io_fields: *mut IoBankPin,
    pub led_fields: *mut u32,
    pub reserved: *mut c_void,
}

impl Default for MessageRef {
    fn default() -> Self {
        let null = std::ptr::null_mut();
        MessageRef {
            message_bitfield: null as *mut i32,
            float_fields: null as *mut f32,
            high_res_angle_fields: null as *mut HighResAngle,
            vector3f_fields: null as *mut Vector3f,
            quaternionf_fields: null as *mut Quaternionf,
            uint64_fields: null as *mut u64,
            enum_fields: null as *mut i32,
            bool_fields: null as *mut bool,
            numbered_float_fields: null as *mut f32,
            io_fields: null as *mut IoBankPin,
            led_fields: null as *mut u32,
            reserved: null,
        }
    }
}

/// `HebiCommandMetadata` / `HebiFeedbackMetadata` (136 bytes on x86_64).
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct Metadata {
    /// Field counts: float, high-res angle, vector3f, quaternionf, uint64, enum, bool,
    /// numbered float, io, led, string, flag.
    pub counts: [u32; 12],
    /// Bit offsets of each field type into `message_bitfield`, in the order of `counts`.
    pub bit_offsets: [u32; 12],
    pub numbered_float_relative_offsets: *const u32,
    pub numbered_float_field_sizes: *const u32,
    pub io_relative_offsets: *const u32,
    pub io_field_sizes: *const u32,
    pub message_bitfield_count: u32,
}

impl Default for Metadata {
    fn default() -> Self {
        Metadata {
            counts: [0; 12],
            bit_offsets: [0; 12],
            numbered_float_relative_offsets: std::ptr::null(),
            numbered_float_field_sizes: std::ptr::null(),
            io_relative_offsets: std::ptr::null(),
            io_field_sizes: std::ptr::null(),
            message_bitfield_count: 0,
        }
    }
}

/// Index of each field type in [`Metadata::counts`] and [`Metadata::bit_offsets`].
pub const FLOAT: usize = 0;
pub const HIGH_RES_ANGLE: usize = 1;
pub const VECTOR3F: usize = 2;
pub const QUATERNIONF: usize = 3;
pub const UINT64: usize = 4;
pub const IO: usize = 8;

/// `HebiIoBankPinResidentType`.
pub const IO_PIN_INTEGER: i32 = 1;
pub const IO_PIN_FLOAT: i32 = 2;

/// Command field indices (`HebiCommandFloatField`, `HebiCommandHighResAngleField`).
pub mod command {
    pub const VELOCITY: u32 = 0;
    pub const EFFORT: u32 = 1;
    pub const POSITION_KP: u32 = 2;
    pub const POSITION_KD: u32 = 4;
    pub const POSITION: u32 = 0;
}

/// Feedback field indices (`HebiFeedbackFloatField`, ...HighResAngle, ...Vector3f, ...Quaternionf,
/// ...UInt64).
pub mod feedback {
    pub const VOLTAGE: u32 = 2;
    pub const VELOCITY: u32 = 3;
    pub const EFFORT: u32 = 4;
    pub const POSITION: u32 = 0;
    pub const ACCELEROMETER: u32 = 0;
    pub const GYRO: u32 = 1;
    pub const ORIENTATION: u32 = 0;
    pub const RECEIVE_TIME_US: u32 = 1;
}

pub type Ptr = *mut c_void;

/// The functions, resolved once from the loaded library.
pub struct Api {
    pub get_library_version: unsafe extern "C" fn(*mut i32, *mut i32, *mut i32) -> Status,
    pub get_last_error: unsafe extern "C" fn() -> *const c_char,
    pub lookup_create: unsafe extern "C" fn(*const *const c_char, usize) -> Ptr,
    pub lookup_release: unsafe extern "C" fn(Ptr),
    pub lookup_entry_list_create: unsafe extern "C" fn(Ptr) -> Ptr,
    pub lookup_entry_list_size: unsafe extern "C" fn(Ptr) -> usize,
    pub lookup_entry_list_name: unsafe extern "C" fn(Ptr, usize, *mut c_char, *mut usize) -> Status,
    pub lookup_entry_list_family:
        unsafe extern "C" fn(Ptr, usize, *mut c_char, *mut usize) -> Status,
    pub lookup_entry_list_release: unsafe extern "C" fn(Ptr),
    pub group_create_imitation: unsafe extern "C" fn(usize) -> Ptr,
    pub group_create_from_names: unsafe extern "C" fn(
        Ptr,
        *const *const c_char,
        usize,
        *const *const c_char,
        usize,
        i32,
    ) -> Ptr,
    pub group_size: unsafe extern "C" fn(Ptr) -> usize,
    pub group_release: unsafe extern "C" fn(Ptr),
    pub group_set_command_lifetime: unsafe extern "C" fn(Ptr, i32) -> Status,
    pub group_get_command_lifetime: unsafe extern "C" fn(Ptr) -> i32,
    pub group_set_feedback_frequency_hz: unsafe extern "C" fn(Ptr, f32) -> Status,
    pub group_get_feedback_frequency_hz: unsafe extern "C" fn(Ptr) -> f32,
    pub group_send_command: unsafe extern "C" fn(Ptr, Ptr) -> Status,
    pub group_send_feedback_request: unsafe extern "C" fn(Ptr) -> Status,
    pub group_get_next_feedback: unsafe extern "C" fn(Ptr, Ptr, i32) -> Status,
    pub group_command_create: unsafe extern "C" fn(usize) -> Ptr,
    pub group_command_clear: unsafe extern "C" fn(Ptr),
    pub group_command_module: unsafe extern "C" fn(Ptr, usize) -> Ptr,
    pub group_command_release: unsafe extern "C" fn(Ptr),
    pub group_feedback_create: unsafe extern "C" fn(usize) -> Ptr,
    pub group_feedback_module: unsafe extern "C" fn(Ptr, usize) -> Ptr,
    pub group_feedback_release: unsafe extern "C" fn(Ptr),
    pub command_get_reference: unsafe extern "C" fn(Ptr, *mut MessageRef),
    pub command_get_metadata: unsafe extern "C" fn(*mut Metadata),
    pub feedback_get_reference: unsafe extern "C" fn(Ptr, *mut MessageRef),
    pub feedback_get_metadata: unsafe extern "C" fn(*mut Metadata),
}

impl Api {
    /// Resolves every function from `lib`.
    ///
    /// # Safety
    /// `lib` must be libhebi 2.x: the symbols are cast to the signatures of `hebi.h`.
    pub unsafe fn resolve(
        lib: &libloading::Library,
    ) -> Result<Api, (&'static str, libloading::Error)> {
        macro_rules! sym {
            ($name:literal) => {
                *lib.get(concat!($name, "\0").as_bytes())
                    .map_err(|e| ($name, e))?
            };
        }
        Ok(Api {
            get_library_version: sym!("hebiGetLibraryVersion"),
            get_last_error: sym!("hebiGetLastError"),
            lookup_create: sym!("hebiLookupCreate"),
            lookup_release: sym!("hebiLookupRelease"),
            lookup_entry_list_create: sym!("hebiCreateLookupEntryList"),
            lookup_entry_list_size: sym!("hebiLookupEntryListGetSize"),
            lookup_entry_list_name: sym!("hebiLookupEntryListGetName"),
            lookup_entry_list_family: sym!("hebiLookupEntryListGetFamily"),
            lookup_entry_list_release: sym!("hebiLookupEntryListRelease"),
            group_create_imitation: sym!("hebiGroupCreateImitation"),
            group_create_from_names: sym!("hebiGroupCreateFromNames"),
            group_size: sym!("hebiGroupGetSize"),
            group_release: sym!("hebiGroupRelease"),
            group_set_command_lifetime: sym!("hebiGroupSetCommandLifetime"),
            group_get_command_lifetime: sym!("hebiGroupGetCommandLifetime"),
            group_set_feedback_frequency_hz: sym!("hebiGroupSetFeedbackFrequencyHz"),
            group_get_feedback_frequency_hz: sym!("hebiGroupGetFeedbackFrequencyHz"),
            group_send_command: sym!("hebiGroupSendCommand"),
            group_send_feedback_request: sym!("hebiGroupSendFeedbackRequest"),
            group_get_next_feedback: sym!("hebiGroupGetNextFeedback"),
            group_command_create: sym!("hebiGroupCommandCreate"),
            group_command_clear: sym!("hebiGroupCommandClear"),
            group_command_module: sym!("hebiGroupCommandGetModuleCommand"),
            group_command_release: sym!("hebiGroupCommandRelease"),
            group_feedback_create: sym!("hebiGroupFeedbackCreate"),
            group_feedback_module: sym!("hebiGroupFeedbackGetModuleFeedback"),
            group_feedback_release: sym!("hebiGroupFeedbackRelease"),
            command_get_reference: sym!("hebiCommandGetReference"),
            command_get_metadata: sym!("hebiCommandGetMetadata"),
            feedback_get_reference: sym!("hebiFeedbackGetReference"),
            feedback_get_metadata: sym!("hebiFeedbackGetMetadata"),
        })
    }
}

/// Whether bit `index` is set in a message's bitfield.
///
/// # Safety
/// `bits` must point to a bitfield of at least `index / 32 + 1` words.
pub unsafe fn bit(bits: *const i32, index: u32) -> bool {
    (*bits.add((index / 32) as usize) as u32 >> (index % 32)) & 1 == 1
}

/// Sets or clears bit `index` in a message's bitfield.
///
/// # Safety
/// As [`bit`], and the bitfield must be writable.
pub unsafe fn set_bit(bits: *mut i32, index: u32, on: bool) {
    let word = bits.add((index / 32) as usize);
    let mask = 1u32 << (index % 32);
    let w = *word as u32;
    *word = if on { w | mask } else { w & !mask } as i32;
}
