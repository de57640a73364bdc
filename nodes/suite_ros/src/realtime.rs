//! The real-time settings of a node's loop thread: SCHED_FIFO, a memory lock, CPU pinning.

/// The real-time settings of a node's loop thread (all optional, off by default).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RealTime {
    /// SCHED_FIFO priority 1..=99; 0: normal scheduling.
    pub priority: i32,
    pub lock_memory: bool,
    /// CPUs the loop thread may run on; empty: any.
    pub cpus: Vec<usize>,
}

/// Applies `rt` to the calling thread (and, for the memory lock, the process), reporting each
/// setting the system refuses (no privilege, no such CPU) and carrying on without it.
pub fn apply_realtime(rt: &RealTime) {
    set_realtime_priority(rt.priority);
    if rt.lock_memory {
        // SAFETY: plain syscall with constant flags.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc != 0 {
            log::warn!("cannot lock the memory (mlockall: {}); running unlocked", std::io::Error::last_os_error());
        } else {
            log::info!("memory locked (mlockall)");
        }
    }
    if !rt.cpus.is_empty() {
        // SAFETY: cpu_set_t is plain data, zeroed then filled with CPU_SET before the syscall.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            for &c in &rt.cpus {
                libc::CPU_SET(c, &mut set);
            }
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if rc != 0 {
            log::warn!(
                "cannot pin the loop to CPUs {:?} (sched_setaffinity: {}); running on any",
                rt.cpus,
                std::io::Error::last_os_error()
            );
        } else {
            log::info!("loop pinned to CPUs {:?}", rt.cpus);
        }
    }
}

/// Puts the calling thread under SCHED_FIFO at `priority` (1..=99), as ros2_control does for
/// its loop, so DDS discovery bursts on a loaded machine cannot starve the control cycle.
/// Without the privilege it logs once and carries on with normal scheduling.
pub fn set_realtime_priority(priority: i32) {
    if priority <= 0 {
        return;
    }
    let param = libc::sched_param { sched_priority: priority.min(99) };
    // SAFETY: plain syscall on the current thread with a valid parameter struct.
    let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
    if rc != 0 {
        log::warn!(
            "cannot use SCHED_FIFO priority {priority} ({}); running with normal scheduling",
            std::io::Error::last_os_error()
        );
    } else {
        log::info!("control loop under SCHED_FIFO priority {priority}");
    }
}
