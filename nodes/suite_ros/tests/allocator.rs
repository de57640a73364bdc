//! The allocator setting of `suite_ros::memory`, in a process of its own (the test reads the
//! process's resident memory, which other tests running beside it would move).

#![cfg(all(target_os = "linux", target_env = "gnu"))]

use suite_ros::memory::{bound_allocator_retention, Retention};

fn rss_kib() -> i64 {
    let status = std::fs::read_to_string("/proc/self/status").expect("/proc/self/status");
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).expect("VmRSS");
    line.split_whitespace().nth(1).and_then(|v| v.parse().ok()).expect("VmRSS in kB")
}

/// What RustDDS does with its receive buffers (256 KiB each, replaced as they fill, with small
/// allocations made between them that outlive them), 64 times: once freed, the 16 MiB go back
/// to the system. Without the fixed threshold glibc serves them from a heap arena after the
/// first one is freed, and freeing them gives back nothing (measured: 0 of 16384 KiB).
#[test]
fn freed_receive_buffers_leave_the_resident_set() {
    if std::env::var_os("GLIBC_TUNABLES").is_some() {
        eprintln!("GLIBC_TUNABLES is set: skipped (the user's tuning wins)");
        return;
    }
    assert_eq!(bound_allocator_retention(), Retention::Bounded);
    const BUFFER: usize = 256 * 1024;
    // The first buffer freed: this is what raises glibc's dynamic threshold.
    drop(std::hint::black_box(vec![1u8; BUFFER]));
    let mut buffers = Vec::new();
    let mut kept = Vec::new();
    for i in 0..64u8 {
        buffers.push(std::hint::black_box(vec![i | 1; BUFFER]));
        kept.push(std::hint::black_box(vec![i; 96]));
    }
    let before = rss_kib();
    drop(buffers);
    let returned = before - rss_kib();
    eprintln!("freed 64 buffers of 256 KiB: the resident set fell by {returned} KiB");
    // 16384 KiB were freed; the bound leaves room for page-table and bookkeeping noise.
    assert!(returned >= 12 * 1024, "only {returned} KiB of 16384 went back to the system");
    drop(kept);
}
