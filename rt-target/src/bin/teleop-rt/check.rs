//! `teleop-rt check`: what this machine gives the rig, before the first enable. Each check
//! reads the system (sysfs, `ip -details -json link`, getrlimit, the kernel's version and
//! command line) and prints `ok`, `FIX` with what to do, or `note`; docs/rig.md walks through
//! the same steps. Nothing is changed.

use std::path::Path;

use rt_target::bus::description::BusConfig;
use rt_target::outln;

use crate::cli::RunArgs;

/// How a check came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Verdict {
    Ok,
    Fix,
    Note,
}

struct Finding {
    verdict: Verdict,
    what: String,
    fix: Option<String>,
}

fn ok(what: String) -> Finding {
    Finding { verdict: Verdict::Ok, what, fix: None }
}

fn fix(what: String, how: String) -> Finding {
    Finding { verdict: Verdict::Fix, what, fix: Some(how) }
}

fn note(what: String) -> Finding {
    Finding { verdict: Verdict::Note, what, fix: None }
}

fn read(path: impl AsRef<Path>) -> Option<String> {
    std::fs::read_to_string(path).ok().map(|s| s.trim().to_owned())
}

/// `ARPHRD_CAN` of `/sys/class/net/<if>/type`.
const ARPHRD_CAN: &str = "280";

/// The bit rates `ip -details -json link show IF` reports: (nominal, data phase), None when the
/// interface has none (vcan).
fn bitrates(interface: &str) -> Result<(Option<u64>, Option<u64>), String> {
    let out = std::process::Command::new("ip")
        .args(["-details", "-json", "link", "show", "dev", interface])
        .output()
        .map_err(|e| format!("cannot run `ip` ({e}): install iproute2"))?;
    if !out.status.success() {
        return Err(format!(
            "`ip -details link show {interface}` failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).map_err(|e| format!("`ip -json` output: {e}"))?;
    let data = &v[0]["linkinfo"]["info_data"];
    Ok((data["bittiming"]["bitrate"].as_u64(), data["data_bittiming"]["bitrate"].as_u64()))
}

/// The interface of `bus` exists, is a CAN interface, is up, at the description's bit rates.
fn can_interface(bus: &BusConfig) -> Finding {
    let (name, dev) = (&bus.name, &bus.interface);
    let sys = Path::new("/sys/class/net").join(dev);
    let want = bus.bitrate;
    let bring_up = match &bus.fd {
        Some(fd) => format!("sudo ip link set {dev} up type can bitrate {want} dbitrate {} fd on", fd.data_bitrate),
        None => format!("sudo ip link set {dev} up type can bitrate {want}"),
    };
    if !sys.exists() {
        return fix(
            format!("CAN bus {name}: no network interface `{dev}` on this machine (no CAN adapter, or its driver is not loaded)"),
            format!("plug in the adapter, check `ip -details link show type can` and `dmesg | grep -i can`, then `{bring_up}`"),
        );
    }
    if read(sys.join("type")).as_deref() != Some(ARPHRD_CAN) {
        return fix(
            format!("CAN bus {name}: `{dev}` is not a CAN interface"),
            "name the rig's CAN interface in the bus description".into(),
        );
    }
    // IFF_UP of the interface's flags: set by `ip link set up` (operstate also needs the bus).
    let flags = read(sys.join("flags")).and_then(|f| u32::from_str_radix(f.trim_start_matches("0x"), 16).ok());
    if flags.is_none_or(|f| f & 1 == 0) {
        return fix(format!("CAN bus {name}: `{dev}` is down"), bring_up);
    }
    let oper = read(sys.join("operstate")).unwrap_or_default();
    match bitrates(dev) {
        Err(e) => fix(format!("CAN bus {name}: `{dev}` is up; its bit rate unknown: {e}"), bring_up),
        Ok((None, _)) => note(format!("CAN bus {name}: `{dev}` is up (operstate {oper}), a virtual bus without a bit rate (vcan)")),
        Ok((Some(got), _)) if got != u64::from(want) => fix(
            format!("CAN bus {name}: `{dev}` runs at {got} bit/s, the bus description says {want}"),
            format!("sudo ip link set {dev} down && {bring_up}"),
        ),
        Ok((Some(_), data)) => match (&bus.fd, data) {
            (Some(fd), d) if d != Some(u64::from(fd.data_bitrate)) => fix(
                format!(
                    "CAN bus {name}: `{dev}` data phase at {}, the description says {} bit/s",
                    d.map_or("none (not CAN FD)".into(), |d| format!("{d} bit/s")),
                    fd.data_bitrate
                ),
                format!("sudo ip link set {dev} down && {bring_up}"),
            ),
            _ if oper != "up" => fix(
                format!("CAN bus {name}: `{dev}` is set up at {want} bit/s but its state is `{oper}` (no other node acknowledges: cable, termination, drives off?)"),
                "check the cable, the 120 ohm termination at both ends and that the drives are powered; `ip -details -statistics link show` shows the error counters".into(),
            ),
            _ => ok(format!("CAN bus {name}: `{dev}` up at {want} bit/s")),
        },
    }
}

/// Whether the process has capability `bit` (`CapEff` of /proc/self/status).
fn has_capability(bit: u32) -> bool {
    read("/proc/self/status")
        .and_then(|s| s.lines().find_map(|l| l.strip_prefix("CapEff:").map(|v| v.trim().to_owned())))
        .and_then(|v| u64::from_str_radix(&v, 16).ok())
        .is_some_and(|caps| caps & (1 << bit) != 0)
}

const CAP_IPC_LOCK: u32 = 14;
const CAP_SYS_NICE: u32 = 23;

/// The soft limit of `resource` (`None`: unlimited).
fn soft_limit(resource: libc::__rlimit_resource_t) -> Option<u64> {
    let mut r = libc::rlimit { rlim_cur: 0, rlim_max: 0 };
    // SAFETY: a valid resource and a valid out pointer.
    let got = unsafe { libc::getrlimit(resource, &mut r) } == 0;
    (got && r.rlim_cur != libc::RLIM_INFINITY).then_some(r.rlim_cur)
}

fn limits_hint(item: &str, value: &str) -> String {
    let user = std::env::var("USER").unwrap_or_else(|_| "<user>".into());
    format!(
        "add `{user} - {item} {value}` to /etc/security/limits.d/teleop.conf and log in again (or `LimitRTPRIO=`/`LimitMEMLOCK=` in a systemd unit)"
    )
}

fn realtime_priority(priority: i32) -> Finding {
    if priority <= 0 {
        return note("real-time priority: not asked for (rt.fifo_priority 0)".into());
    }
    if has_capability(CAP_SYS_NICE) {
        return ok(format!("real-time priority: SCHED_FIFO {priority} allowed (CAP_SYS_NICE, e.g. root)"));
    }
    match soft_limit(libc::RLIMIT_RTPRIO) {
        None => ok(format!("real-time priority: SCHED_FIFO {priority} allowed (RLIMIT_RTPRIO unlimited)")),
        Some(n) if n >= priority as u64 => ok(format!("real-time priority: SCHED_FIFO {priority} allowed (RLIMIT_RTPRIO {n})")),
        Some(n) => fix(
            format!("real-time priority: RLIMIT_RTPRIO is {n}, the loop asks for SCHED_FIFO {priority} (it would run with normal scheduling)"),
            limits_hint("rtprio", &priority.to_string()),
        ),
    }
}

fn memory_lock(lock: bool) -> Finding {
    if !lock {
        return note("memory lock: not asked for (rt.lock_memory false)".into());
    }
    if has_capability(CAP_IPC_LOCK) {
        return ok("memory lock: mlockall allowed (CAP_IPC_LOCK, e.g. root)".into());
    }
    match soft_limit(libc::RLIMIT_MEMLOCK) {
        None => ok("memory lock: mlockall allowed (RLIMIT_MEMLOCK unlimited)".into()),
        Some(n) => fix(
            format!(
                "memory lock: RLIMIT_MEMLOCK is {} KiB; mlockall of the whole process (its future allocations too) needs it unlimited",
                n / 1024
            ),
            limits_hint("memlock", "unlimited"),
        ),
    }
}

/// The kernel's version string (`uname -v`), which names its preemption model.
fn kernel_version() -> String {
    // SAFETY: uname fills a zeroed struct; its fields are NUL-terminated.
    unsafe {
        let mut u: libc::utsname = std::mem::zeroed();
        if libc::uname(&mut u) != 0 {
            return String::new();
        }
        std::ffi::CStr::from_ptr(u.version.as_ptr()).to_string_lossy().into_owned()
    }
}

fn preemption() -> Finding {
    let version = kernel_version();
    let realtime = read("/sys/kernel/realtime").as_deref() == Some("1");
    if realtime || version.contains("PREEMPT_RT") {
        return ok(format!("kernel: PREEMPT_RT ({version})"));
    }
    let model = if version.contains("PREEMPT_DYNAMIC") {
        "PREEMPT_DYNAMIC (preemptible, not real-time)"
    } else if version.contains("PREEMPT") {
        "PREEMPT (preemptible, not real-time)"
    } else {
        "no kernel preemption"
    };
    fix(
        format!("kernel: {model}: `uname -v` is `{version}`; wake-up latencies of milliseconds are possible"),
        "boot a PREEMPT_RT kernel (Debian: `sudo apt install linux-image-rt-amd64`, then reboot into it)".into(),
    )
}

fn isolation(cpu: Option<usize>) -> Finding {
    let Some(cpu) = cpu else {
        return note("CPU isolation: the loop is not pinned (rt.cpu null)".into());
    };
    let isolated = read("/sys/devices/system/cpu/isolated").unwrap_or_default();
    let listed = isolated.split(',').filter(|s| !s.is_empty()).any(|r| match r.split_once('-') {
        Some((a, b)) => a.parse::<usize>().is_ok_and(|a| a <= cpu) && b.parse::<usize>().is_ok_and(|b| cpu <= b),
        None => r.parse::<usize>() == Ok(cpu),
    });
    let online = read("/sys/devices/system/cpu/online").unwrap_or_default();
    if !listed {
        return fix(
            format!(
                "CPU isolation: CPU {cpu} (rt.cpu) is not isolated (isolated: `{}`, online: `{online}`)",
                if isolated.is_empty() { "none" } else { &isolated }
            ),
            format!("add `isolcpus={cpu} nohz_full={cpu} rcu_nocbs={cpu} irqaffinity=0` to the kernel command line (GRUB_CMDLINE_LINUX in /etc/default/grub, `sudo update-grub`), reboot"),
        );
    }
    // Interrupts land on the isolated CPU unless the default affinity leaves it out.
    let mask = read("/proc/irq/default_smp_affinity").unwrap_or_default();
    let bits = u128::from_str_radix(&mask.replace(',', ""), 16).unwrap_or(u128::MAX);
    if cpu < 128 && bits & (1 << cpu) != 0 {
        return fix(
            format!("CPU isolation: CPU {cpu} isolated, but new interrupts may land on it (/proc/irq/default_smp_affinity {mask})"),
            format!("boot with `irqaffinity=0`, or write a mask without CPU {cpu} to /proc/irq/default_smp_affinity and each /proc/irq/*/smp_affinity"),
        );
    }
    ok(format!("CPU isolation: CPU {cpu} isolated (isolated: `{isolated}`), interrupts kept off it"))
}

/// Runs every check; prints them and returns the exit status (0 all ok, 1 something to fix).
pub fn check(a: &RunArgs) -> Result<i32, String> {
    let (cfg, desc, _) = crate::run::described(a)?;
    let mut findings = Vec::new();
    let can: Vec<&BusConfig> = desc.buses.iter().filter(|b| b.interface != "inproc").collect();
    if can.is_empty() {
        findings.push(note(format!(
            "CAN: the bus description ({}) has no SocketCAN interface, every bus is `inproc` (the virtual rig): \
             give the rig's with --bus to check its interfaces",
            a.bus.as_deref().unwrap_or("the shipped data/bus.json")
        )));
    }
    findings.extend(can.into_iter().map(can_interface));
    findings.push(realtime_priority(cfg.rt.fifo_priority));
    findings.push(memory_lock(cfg.rt.lock_memory));
    findings.push(preemption());
    findings.push(isolation(cfg.rt.cpu));
    for f in &findings {
        let tag = match f.verdict {
            Verdict::Ok => "ok  ",
            Verdict::Fix => "FIX ",
            Verdict::Note => "note",
        };
        outln!("{tag}  {}", f.what);
        if let Some(how) = &f.fix {
            outln!("      fix: {how}");
        }
    }
    let to_fix = findings.iter().filter(|f| f.verdict == Verdict::Fix).count();
    let fine = findings.iter().filter(|f| f.verdict == Verdict::Ok).count();
    outln!("TELEOP-RT-CHECK ok={fine} fix={to_fix}");
    Ok(if to_fix == 0 { 0 } else { 1 })
}
