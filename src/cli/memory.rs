//! The allocator's policy while live frames are planned: glibc keeps the memory of one frame's
//! buffers for the next instead of giving it back to the system at every frame.
//!
//! A raw D435 frame makes about 20 MB of fresh buffers (the one-frame bag, the decoded
//! images, the cloud, the kept points). glibc's thresholds are dynamic: a freed mapped buffer
//! raises the map threshold to its size (and the trim threshold to twice that), but the
//! frames' buffers differ in size, so many were still mapped anew and unmapped when freed, and
//! the heap's free top was given back; every frame faulted its pages in again, which was half
//! of the arrival-to-planned latency at 30 Hz (p50 25 ms, 13 ms with the pages kept;
//! docs/benchmarks.md). Here buffers up to 32 MiB (the largest map threshold glibc documents)
//! come from the heap, and each of glibc's arenas keeps up to 64 MiB of free top. What live
//! holds is bounded as before (its buffer's budget, RustDDS's caches), plus that per arena.

/// The largest buffer taken from the heap rather than mapped on its own.
#[cfg(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64"))]
const HEAP_BUFFERS_UP_TO: libc::c_int = 32 * 1024 * 1024;

/// The free memory at an arena's top that is kept rather than given back.
#[cfg(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64"))]
const KEPT_FREE_TOP: libc::c_int = 64 * 1024 * 1024;

/// Whether the user set glibc's malloc policy (its variables, or a malloc tunable): then the
/// user's choice stands.
fn user_set_policy(variable: impl Fn(&str) -> Option<String>) -> bool {
    variable("MALLOC_MMAP_THRESHOLD_").is_some()
        || variable("MALLOC_TRIM_THRESHOLD_").is_some()
        || variable("GLIBC_TUNABLES").is_some_and(|tunables| tunables.contains("glibc.malloc."))
}

/// Keeps freed frame buffers for the next frame, before live's threads start; a no-op where
/// the allocator is not 64-bit glibc's or the user set its policy.
pub fn keep_frame_buffers() {
    if !user_set_policy(|name| std::env::var(name).ok()) {
        set_policy();
    }
}

#[cfg(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64"))]
#[allow(unsafe_code)]
fn set_policy() {
    // SAFETY: `mallopt` takes two integers and changes glibc's malloc parameters under its
    // own lock; it reads no memory of ours. It returns 1 when the value was taken. The trim
    // threshold is set only after the map threshold was: alone, it would turn the dynamic
    // thresholds off and leave buffers mapped anew (the slowest policy measured).
    unsafe {
        if libc::mallopt(libc::M_MMAP_THRESHOLD, HEAP_BUFFERS_UP_TO) == 1 {
            libc::mallopt(libc::M_TRIM_THRESHOLD, KEPT_FREE_TOP);
        }
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu", target_pointer_width = "64")))]
fn set_policy() {}

#[cfg(test)]
mod tests {
    use super::user_set_policy;

    #[test]
    fn a_users_own_malloc_setting_stands_and_other_tunables_do_not_count() {
        let only = |set: &'static str, value: &'static str| {
            move |name: &str| (name == set).then(|| value.to_owned())
        };
        assert!(!user_set_policy(|_| None));
        assert!(user_set_policy(only("MALLOC_MMAP_THRESHOLD_", "131072")));
        assert!(user_set_policy(only("MALLOC_TRIM_THRESHOLD_", "0")));
        assert!(user_set_policy(only(
            "GLIBC_TUNABLES",
            "glibc.rtld.optional_static_tls=512:glibc.malloc.arena_max=2"
        )));
        assert!(!user_set_policy(only(
            "GLIBC_TUNABLES",
            "glibc.rtld.optional_static_tls=512"
        )));
    }
}
