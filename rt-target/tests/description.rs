//! The bus description refuses what the master could not run, with a message naming it.

use rt_target::bus::description::BusDescription;

type Edit = Box<dyn Fn(&mut serde_json::Value)>;

fn edited(edit: impl Fn(&mut serde_json::Value)) -> String {
    let mut v: serde_json::Value = serde_json::from_str(rt_target::DEFAULT_BUS_JSON).unwrap();
    edit(&mut v);
    match BusDescription::from_json(&v.to_string()) {
        Ok(_) => String::from("accepted"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn invalid_descriptions_are_refused_with_the_reason() {
    assert_eq!(edited(|_| {}), "accepted");
    let cases: [(&str, Edit); 7] = [
        ("node id 2 used twice", Box::new(|v| v["buses"][0]["nodes"][0]["node_id"] = 2.into())),
        ("Master joint 1 is driven by two nodes", Box::new(|v| v["buses"][1]["nodes"][0]["joint"] = 1.into())),
        (
            "TargetTorque must be mapped exactly once",
            Box::new(|v| v["buses"][0]["nodes"][0]["rpdo"][0] = serde_json::json!(["controlword"])),
        ),
        (
            "rpdo 1 cannot carry Statusword",
            Box::new(|v| {
                v["buses"][0]["nodes"][0]["rpdo"][0] = serde_json::json!(["controlword", "target_torque", "statusword"])
            }),
        ),
        (
            "tpdo 1: 3 objects, 10 bytes (max 8 objects, 8 bytes)",
            Box::new(|v| {
                v["buses"][0]["nodes"][0]["tpdo"][0] =
                    serde_json::json!(["statusword", "position_actual", "velocity_actual"])
            }),
        ),
        (
            "heartbeat_timeout_ms must exceed",
            Box::new(|v| v["buses"][0]["nodes"][0]["heartbeat_timeout_ms"] = 10.into()),
        ),
        (
            "unknown variant `speed`",
            Box::new(|v| v["buses"][0]["nodes"][0]["tpdo"][0] = serde_json::json!(["statusword", "speed"])),
        ),
    ];
    for (needle, edit) in cases {
        let msg = edited(edit);
        assert!(msg.contains(needle), "expected `{needle}` in `{msg}`");
    }
}

#[test]
fn a_cycle_rate_outside_the_loops_range_is_refused() {
    // 1e-9 Hz was accepted: one cycle of the virtual rig then advanced its plants by 30 years.
    for hz in [1e-9, 5.0, 20_000.0] {
        let text = rt_target::DEFAULT_BUS_JSON.replacen("\"cycle_hz\": 1000.0", &format!("\"cycle_hz\": {hz:?}"), 1);
        assert_ne!(text, rt_target::DEFAULT_BUS_JSON);
        let e = BusDescription::from_json(&text).unwrap_err().to_string();
        assert!(e.contains("cycle_hz"), "{e}");
    }
}
