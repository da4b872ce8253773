//! Caller-owned storage blocks ([`VdCascade`], [`VdVdo`], [`VdSmo`]): a tag word, then the
//! object, built in place by `emplace` and found again by `object`.

use core::mem::{align_of, size_of};

use vd_core::{CascadeController, SlidingModeObserver, VoltageDropObserver};

const MAGIC: u64 = 0x7664_7264_6f6e_6531; // "vdrdone1"

/// Words (8 bytes) of [`VdCascade`] storage: 8 bytes of tag and the controller.
pub const VD_CASCADE_STORAGE_WORDS: usize = 288;
/// Words (8 bytes) of [`VdVdo`] storage.
pub const VD_VDO_STORAGE_WORDS: usize = 16;
/// Words (8 bytes) of [`VdSmo`] storage.
pub const VD_SMO_STORAGE_WORDS: usize = 32;

/// Storage of one cascade controller (opaque; declare it anywhere, initialise it with
/// `vd_cascade_init`). 2304 bytes, 8-byte aligned.
#[repr(C)]
pub struct VdCascade {
    opaque: [u64; VD_CASCADE_STORAGE_WORDS],
}

/// Storage of one stand-alone voltage drop observer (opaque; `vd_vdo_init`).
#[repr(C)]
pub struct VdVdo {
    opaque: [u64; VD_VDO_STORAGE_WORDS],
}

/// Storage of one stand-alone sliding mode observer (opaque; `vd_smo_init`).
#[repr(C)]
pub struct VdSmo {
    opaque: [u64; VD_SMO_STORAGE_WORDS],
}

/// Storage: a tag word, then the object.
pub(crate) trait Storage {
    type Object;
    fn words(&mut self) -> *mut u64;
}

macro_rules! storage {
    ($storage:ty, $object:ty) => {
        impl Storage for $storage {
            type Object = $object;
            fn words(&mut self) -> *mut u64 {
                self.opaque.as_mut_ptr()
            }
        }
        // the object fits behind the tag, and 8-byte alignment suffices
        const _: () = assert!(
            size_of::<$object>() + 8 <= size_of::<$storage>(),
            "the object outgrew its opaque storage: raise its VD_*_STORAGE_WORDS (an ABI change)"
        );
        const _: () = assert!(
            align_of::<$object>() <= 8,
            "the storage is only 8-byte aligned"
        );
    };
}

storage!(VdCascade, CascadeController<f32>);
storage!(VdVdo, VoltageDropObserver<f32>);
storage!(VdSmo, SlidingModeObserver<f32>);

/// Writes `object` into `storage` and tags it.
pub(crate) fn emplace<S: Storage>(storage: &mut S, object: S::Object) {
    let words = storage.words();
    // SAFETY: the storage holds the tag word and, behind it, room for the object (asserted at
    // compile time), 8-byte aligned (≥ the object's alignment); the storage is exclusively ours.
    unsafe {
        words.add(1).cast::<S::Object>().write(object);
        words.write(MAGIC);
    }
}

/// The object in `storage`, if a `vd_*_init` put one there.
pub(crate) fn object<S: Storage>(storage: &mut S) -> Option<&mut S::Object> {
    let words = storage.words();
    // SAFETY: the tag is a plain word of the caller's storage; when it is ours, `emplace` wrote
    // a valid object behind it, to which `storage` (a unique reference) gives exclusive access.
    unsafe { (words.read() == MAGIC).then(|| &mut *words.add(1).cast::<S::Object>()) }
}
