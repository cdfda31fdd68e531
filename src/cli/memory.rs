//! The allocator's policy while live frames are planned: glibc keeps the memory of one frame's
//! buffers for the next instead of giving it back to the system at every frame.
//!
//! A raw D435 frame makes about 20 MB of fresh buffers (the one-frame bag, the decoded
//! images, the cloud, the kept points). glibc maps buffers that large anew and unmaps them when
//! freed, and trims its heap's free top as soon as it passes 128 KiB; so every frame faulted
//! its pages in again, which was half of the arrival-to-planned latency at 30 Hz (p50 25 ms,
//! 13 ms with the pages kept; docs/benchmarks.md). Here buffers up to 32 MiB (glibc's largest
//! threshold) come from the heap, and up to 64 MiB of free heap top is kept. What live holds
//! is bounded as before (its buffer's budget, RustDDS's caches), plus that 64 MiB.

/// The largest buffer taken from the heap rather than mapped on its own (glibc's maximum).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const HEAP_BUFFERS_UP_TO: libc::c_int = 32 * 1024 * 1024;

/// The free memory at the heap's top that is kept rather than given back.
#[cfg(all(target_os = "linux", target_env = "gnu"))]
const KEPT_FREE_TOP: libc::c_int = 64 * 1024 * 1024;

/// The environment variables by which a user sets glibc's malloc policy: when one is set, the
/// user's choice stands.
const USER_POLICY: [&str; 3] = [
    "MALLOC_MMAP_THRESHOLD_",
    "MALLOC_TRIM_THRESHOLD_",
    "GLIBC_TUNABLES",
];

/// Keeps freed frame buffers for the next frame, before live's threads start; a no-op where
/// the allocator is not glibc's or the user set its policy.
pub fn keep_frame_buffers() {
    if USER_POLICY
        .iter()
        .any(|name| std::env::var_os(name).is_some())
    {
        return;
    }
    set_policy();
}

#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
fn set_policy() {
    // SAFETY: `mallopt` takes two integers and changes glibc's malloc parameters under its
    // own lock; it reads no memory of ours. The values are within glibc's bounds (a refused
    // value returns 0 and changes nothing, which leaves the default policy).
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, HEAP_BUFFERS_UP_TO);
        libc::mallopt(libc::M_TRIM_THRESHOLD, KEPT_FREE_TOP);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn set_policy() {}
