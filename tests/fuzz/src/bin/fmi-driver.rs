//! `fmi-driver DIR CALL_LIMIT_S`: reads a case (JSON) on stdin, runs it against the FMU
//! unpacked in DIR and prints the verdict (JSON) on stdout. Exits 0 whatever the verdict; a
//! signal or another exit status means the FMU crashed the process.

use std::io::Read;
use std::time::Duration;

use fuzz_tests::calls::Case;
use fuzz_tests::driver::Driver;
use fuzz_tests::fmu::ModelInfo;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (Some(dir), Some(limit)) = (args.get(1), args.get(2).and_then(|s| s.parse::<f64>().ok())) else {
        eprintln!("usage: fmi-driver DIR CALL_LIMIT_S < case.json");
        std::process::exit(2);
    };
    let mut text = String::new();
    if let Err(e) = std::io::stdin().read_to_string(&mut text) {
        eprintln!("fmi-driver: stdin: {e}");
        std::process::exit(2);
    }
    let case: Case = match serde_json::from_str(&text) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("fmi-driver: not a case: {e}");
            std::process::exit(2);
        }
    };
    let info = match ModelInfo::read(std::path::Path::new(dir)) {
        Ok(i) => i,
        Err(e) => {
            eprintln!("fmi-driver: {e}");
            std::process::exit(2);
        }
    };
    let verdict = match Driver::new(&info, Duration::from_secs_f64(limit)) {
        Ok(d) => d.run(&case),
        Err(e) => {
            eprintln!("fmi-driver: {e}");
            std::process::exit(2);
        }
    };
    println!("{}", serde_json::to_string(&verdict).expect("a verdict serializes"));
}
