//! The allocator settings of a long-running node.
//!
//! RustDDS receives into 256 KiB buffers and replaces one whenever less than a datagram's room
//! is left in it. glibc serves a block that large with its own mmap only until the first such
//! block is freed: then it raises its mmap threshold above that size (the "dynamic threshold"),
//! and every later buffer comes from a heap arena, between small allocations that outlive it.
//! Freed, those 256 KiB stay resident, and each burst of discovery traffic (a participant that
//! joins) leaves the process a few hundred KiB larger: the steps of issue 17's soak. A fixed
//! threshold keeps every such buffer in a mapping of its own that goes back to the system when
//! the buffer is freed; it costs one mmap and munmap a buffer, on the DDS thread (the control
//! loops do not allocate, so an idle node makes none).

/// Blocks of this size and larger get a mapping of their own: glibc's default starting value
/// (128 KiB, `DEFAULT_MMAP_THRESHOLD_MIN`), kept fixed instead of rising.
pub const MMAP_THRESHOLD: usize = 128 * 1024;

/// What [`bound_allocator_retention`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Retention {
    /// The mmap threshold is fixed at [`MMAP_THRESHOLD`].
    Bounded,
    /// `GLIBC_TUNABLES` sets the threshold: the user's value stands.
    UserTuned,
    /// glibc refused the setting, or this is not glibc: the allocator's defaults stand.
    Unchanged,
}

/// Fixes the allocator's mmap threshold (see the module comment). Called first thing in a node,
/// before the DDS threads exist; a `glibc.malloc.mmap_threshold` in `GLIBC_TUNABLES` wins.
pub fn bound_allocator_retention() -> Retention {
    if std::env::var("GLIBC_TUNABLES").is_ok_and(|t| t.contains("glibc.malloc.mmap_threshold")) {
        return Retention::UserTuned;
    }
    set_mmap_threshold()
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn set_mmap_threshold() -> Retention {
    // SAFETY: mallopt takes two plain integers; setting M_MMAP_THRESHOLD also turns off the
    // dynamic adjustment (mallopt(3)).
    if unsafe { libc::mallopt(libc::M_MMAP_THRESHOLD, MMAP_THRESHOLD as libc::c_int) } == 1 {
        Retention::Bounded
    } else {
        Retention::Unchanged
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_mmap_threshold() -> Retention {
    Retention::Unchanged
}
