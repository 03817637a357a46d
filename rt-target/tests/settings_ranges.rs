//! Settings outside their ranges are refused before anything starts, with a message naming the
//! setting, its value and the allowed range (they used to be accepted and then panic, wrap the
//! loop's deadlines, or never stop).

use rt_target::teleop::ranges::{self, SETTINGS};
use rt_target::teleop::TeleopConfig;

/// The shipped settings with `path` (dotted) set to the JSON `value`.
fn with(path: &str, value: &str) -> Result<TeleopConfig, String> {
    let mut v: serde_json::Value = serde_json::from_str(rt_target::DEFAULT_TELEOP_JSON).unwrap();
    let mut at = &mut v;
    for k in path.split('.') {
        at = &mut at[k];
    }
    *at = serde_json::from_str(value).unwrap();
    TeleopConfig::from_json(&v.to_string())
}

fn refused(path: &str, value: &str) -> String {
    match with(path, value) {
        Ok(_) => panic!("{path} = {value} accepted"),
        Err(e) => e,
    }
}

#[test]
fn absurd_settings_are_refused_naming_setting_value_and_range() {
    for (path, value, shown) in [
        ("telemetry.ring_capacity", "18446744073709551615", " = 18446744073709551615 "),
        ("telemetry.ring_capacity", "4611686018427387904", " = 4611686018427387904 "),
        ("loop.histogram_max_us", "2305843009213693952", " = 2305843009213693952 "),
        ("loop.time_scale", "1e300", " = 1e300 "),
        ("loop.rate_hz", "0.001", " = 0.001 "),
        ("states.align_cycles", "0", " = 0 "),
        ("states.shutdown_cycles", "4294967295", " = 4294967295 "),
        ("states.enable_timeout_ms", "18446744073709551615", " = 18446744073709551615 "),
        ("safety.feedback_timeout_cycles", "0", " = 0 "),
        ("safety.following_error_max", "[0.2, 0.2, 0.2, 0.4, 0.4, 1e9]", "[5] = 1000000000.0 "),
        ("telemetry.decimation", "0", " = 0 "),
        ("virtual_rig.emulate_poll_us", "0", " = 0 "),
    ] {
        let e = refused(path, value);
        assert!(e.contains(&format!("{path}{shown}")), "{path} = {value}: {e}");
        assert!(e.contains("is outside the allowed range ["), "{path}: {e}");
    }
}

#[test]
fn the_shipped_settings_and_the_range_table_agree() {
    for json in [rt_target::DEFAULT_TELEOP_JSON, include_str!("../data/teleop-vm.json")] {
        TeleopConfig::from_json(json).expect("shipped settings within their ranges");
    }
    // Every range is a real interval, and every setting name is unique.
    let mut names: Vec<&str> = SETTINGS.iter().map(|s| s.name).collect();
    assert!(SETTINGS.iter().all(|s| s.range.min <= s.range.max));
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), SETTINGS.len());
    // The edges of a range are inside it.
    let e = refused("states.align_cycles", "10001");
    assert!(e.contains("[1, 10000]"), "{e}");
    with("states.align_cycles", "1").expect("1 cycle is allowed");
    with("states.align_cycles", "10000").expect("10000 cycles are allowed");
}

#[test]
fn the_rate_and_slow_motion_bound_the_wall_period_and_the_shutdown() {
    let cfg = TeleopConfig::defaults();
    ranges::check_timing(&cfg, 1000.0).unwrap();
    for rate in [0.001, 5.0, 20_000.0, f64::NAN] {
        let e = ranges::check_timing(&cfg, rate).unwrap_err();
        assert!(e.contains("allowed range [10, 10000] Hz"), "{rate}: {e}");
    }
    // 100 x slow motion at 1 kHz: a 0.1 s wall period, the longest allowed; at 500 Hz, 0.2 s.
    let mut slow = cfg.clone();
    slow.cycle.time_scale = Some(100.0);
    ranges::check_timing(&slow, 1000.0).unwrap();
    assert!(ranges::check_timing(&slow, 500.0).unwrap_err().contains("wall-clock period"));
    // 5 shutdown cycles of 0.1 s fit in 1 s; 20 do not.
    slow.states.shutdown_cycles = 20;
    assert!(ranges::check_timing(&slow, 1000.0).unwrap_err().contains("states.shutdown_cycles"));
}
