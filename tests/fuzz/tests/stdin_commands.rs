//! Random and near-valid `teleop-rt` stdin lines into the command parser: a command or a
//! message, never a panic; what is accepted is finite and prints back as what it parses from.

use proptest::prelude::*;

use fuzz_tests::run;
use rt_target::teleop::{Command, Injection};

const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/stdin_commands.txt");

fn line() -> impl Strategy<Value = String> {
    let verb = prop_oneof![
        Just("enable"),
        Just("disable"),
        Just("deadman"),
        Just("clutch"),
        Just("reset"),
        Just("gain"),
        Just("gp"),
        Just("inject"),
        Just("quit"),
        Just("exit"),
        Just(""),
        Just("GAIN"),
    ];
    let arg = prop_oneof![
        Just("on".to_owned()),
        Just("off".to_owned()),
        Just("1".to_owned()),
        Just("0".to_owned()),
        Just("nan".to_owned()),
        Just("inf".to_owned()),
        Just("-1".to_owned()),
        Just("1e308".to_owned()),
        Just("1e-320".to_owned()),
        Just("0x".to_owned()),
        Just("0xFFFFFFFFFFFFFFFFFF".to_owned()),
        "(silence|restore|corrupt|bus-off|bus-on)(:[0-9a-fx,]{0,12})?",
        "[ -~]{0,16}",
        "\\PC{0,8}",
        any::<f64>().prop_map(|x| x.to_string()),
    ];
    prop_oneof![
        6 => (verb, arg, "[ \t]{0,3}").prop_map(|(v, a, sp)| format!("{sp}{v} {a}{sp}")),
        1 => "\\PC{0,40}",
    ]
}

#[test]
fn stdin_lines_parse_or_explain() {
    run("stdin_commands parse", 5.0, REGRESSIONS, line(), |l| match Command::parse(&l) {
        Err(e) if e.trim().is_empty() => Err(format!("`{l}`: a refusal without a message")),
        Err(_) => Ok(()),
        Ok(Command::Gain(g)) if !(g.is_finite() && g > 0.0) => Err(format!("`{l}`: gain {g} accepted")),
        Ok(Command::Inject(i)) => {
            let again = Injection::parse(&i.to_string());
            if again != Ok(i) {
                return Err(format!("`{l}`: {i:?} prints as `{i}`, which parses as {again:?}"));
            }
            Ok(())
        }
        Ok(_) => Ok(()),
    });
}
