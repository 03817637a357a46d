//! Telemetry's cost on the loop thread: one push of a `Sample` (what a cycle hands out every
//! `decimation` cycles) and of a `TimingSample` (every cycle) into the SPSC ring, with a
//! consumer draining on another thread as the telemetry thread does; and the push into a full
//! ring (the drop path); the wall-clock read that stamps each pushed sample. For comparison, the
//! telemetry thread's work per sample: its JSON, and a recorded cycle (JSON and MCAP).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use rt_target::rt::ring;
use rt_target::telemetry::{json, Sample, TimingSample};

fn sample() -> Sample {
    let inputs = teleop_core::TickInputs { master_q: [0.1, 1.5, 0.42, 0.0, 0.1, -0.1], ..Default::default() };
    Sample { cycle: 1234, t_ns: 1_234_000_000, inputs, ..Sample::default() }
}

fn pushes(c: &mut Criterion) {
    let stop = Arc::new(AtomicBool::new(false));
    let (mut tx, mut rx) = ring::<Sample>(1024);
    let (mut ttx, mut trx) = ring::<TimingSample>(8192);
    let s = Arc::clone(&stop);
    let drain = std::thread::spawn(move || {
        while !s.load(Ordering::Relaxed) {
            while rx.pop().is_some() {}
            while trx.pop().is_some() {}
            std::hint::spin_loop();
        }
    });
    let x = sample();
    c.bench_function("ring push Sample (drained)", |b| b.iter(|| tx.push(std::hint::black_box(x))));
    let t = TimingSample { latency_ns: 40_000, period_ns: 1_000_000, work_ns: 14_000, missed: false };
    c.bench_function("ring push TimingSample (drained)", |b| b.iter(|| ttx.push(std::hint::black_box(t))));
    stop.store(true, Ordering::Relaxed);
    drain.join().unwrap();

    let (mut full, _keep) = ring::<Sample>(16);
    while full.push(x) {}
    c.bench_function("ring push Sample (full: dropped)", |b| b.iter(|| full.push(std::hint::black_box(x))));

    c.bench_function("telemetry thread: JSON of one sample (every sample key)", |b| {
        b.iter(|| {
            json::sample_payloads(std::hint::black_box(&x), &[0; rt_target::telemetry::SAMPLE_KEYS.len()])
                .iter()
                .map(|v| v.to_string().len())
                .sum::<usize>()
        })
    });

    c.bench_function("wall clock read (stamps each pushed sample)", |b| b.iter(teleop_telemetry::wall_clock_ns));

    let path = std::env::temp_dir().join(format!("ring-bench-{}.mcap", std::process::id()));
    let mut rec = teleop_telemetry::record::Recorder::create(&path, "bench", &[]).unwrap();
    c.bench_function("telemetry thread: one cycle recorded (every sample key, Foxglove, MCAP)", |b| {
        b.iter(|| {
            for k in rt_target::telemetry::SAMPLE {
                let v = json::sample_payload(k, std::hint::black_box(&x), 0);
                rec.write_payload("sim", k, &v, 1).unwrap();
            }
        })
    });
    rec.finish().unwrap();
    let _ = std::fs::remove_file(&path);
}

criterion_group!(benches, pushes);
criterion_main!(benches);
