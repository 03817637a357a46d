//! Real-time setup of the process and the loop's thread: memory locking, `SCHED_FIFO`, CPU
//! affinity. Each step is tried and, when the system refuses it (no `CAP_SYS_NICE`, a container,
//! a VM), reported as a warning: the loop then runs with ordinary scheduling, never aborts.

use serde::Deserialize;

/// What to ask for (the `rt` section of `data/teleop.json`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtSettings {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)`: no page faults in the loop.
    pub lock_memory: bool,
    /// `SCHED_FIFO` priority of the loop's thread (1..=99); 0 keeps normal scheduling.
    pub fifo_priority: i32,
    /// CPU to pin the loop's thread to; `null` leaves it free.
    pub cpu: Option<usize>,
}

/// What was granted.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct RtOutcome {
    /// Memory locked.
    pub memory_locked: bool,
    /// `SCHED_FIFO` at this priority.
    pub fifo: Option<i32>,
    /// Pinned to this CPU.
    pub cpu: Option<usize>,
    /// One line per refused request, with the reason.
    pub warnings: Vec<String>,
}

fn os_error() -> std::io::Error {
    std::io::Error::last_os_error()
}

/// Locks the process's memory, as asked; call before the loop's thread starts.
pub fn lock_memory(settings: &RtSettings, out: &mut RtOutcome) {
    if !settings.lock_memory {
        return;
    }
    // SAFETY: no pointers; flags are valid.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } == 0 {
        out.memory_locked = true;
    } else {
        out.warnings.push(format!("mlockall refused ({}): page faults may delay the loop", os_error()));
    }
}

/// Sets the calling thread's scheduling and affinity, as asked; call on the loop's thread.
pub fn setup_thread(settings: &RtSettings, out: &mut RtOutcome) {
    if let Some(cpu) = settings.cpu {
        // SAFETY: a zeroed cpu_set_t is a valid empty set; CPU_SET stays within it for cpu < 1024.
        let ok = cpu < libc::CPU_SETSIZE as usize
            && unsafe {
                let mut set: libc::cpu_set_t = std::mem::zeroed();
                libc::CPU_SET(cpu, &mut set);
                libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0
            };
        if ok {
            out.cpu = Some(cpu);
        } else {
            out.warnings.push(format!("CPU affinity to CPU {cpu} refused ({})", os_error()));
        }
    }
    if settings.fifo_priority > 0 {
        let param = libc::sched_param { sched_priority: settings.fifo_priority };
        // SAFETY: a valid sched_param for the calling thread.
        let r = unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if r == 0 {
            out.fifo = Some(settings.fifo_priority);
        } else {
            out.warnings.push(format!(
                "SCHED_FIFO priority {} refused ({}): the loop runs with normal scheduling",
                settings.fifo_priority,
                std::io::Error::from_raw_os_error(r)
            ));
        }
    }
}
