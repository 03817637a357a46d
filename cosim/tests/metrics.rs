//! Metrics on synthetic signals with known answers, and the boundary geometry against
//! closed forms.

use cosim::metrics::{boundary, signals, tracking, Region};
use cosim::scenario::{BoundarySpec, TrackingSpec};
use cosim::truth::Errors;
use cosim::Trace;

fn trace(n: usize, dt: f64, f: impl Fn(f64) -> Vec<(&'static str, f64)>) -> Trace {
    let names: Vec<String> =
        std::iter::once("time".to_owned()).chain(f(0.0).iter().map(|(k, _)| k.to_string())).collect();
    let mut t = Trace::with_capacity(names, n);
    for k in 0..n {
        let time = k as f64 * dt;
        t.push(std::iter::once(time).chain(f(time).into_iter().map(|(_, v)| v)));
    }
    t
}

const SPEC: TrackingSpec = TrackingSpec { max_pos: 0.005, max_rot_deg: 5.0 };

/// Errors `f(t) = (pos, rot)` on `n` rows of `dt`, anchored at 0.
fn errors(n: usize, dt: f64, f: impl Fn(f64) -> (f64, f64)) -> Errors {
    let time: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
    let (pos, rot) = time.iter().map(|&t| f(t)).unzip();
    Errors { time, pos, rot, anchored_at: 0.0 }
}

#[test]
fn tracking_ignores_the_settling_time_and_finds_the_peak() {
    // A start spike of 20 mm at t < 0.5 s, then 3 mm x |sin(2 pi t)| with a peak at 0.25 s
    // phases, and a rotation error of 4 deg peaking at t = 1.7 s.
    let tr = errors(3001, 1e-3, |t| {
        let pos = if t < 0.5 { 0.020 } else { 0.003 * (std::f64::consts::TAU * t).sin().abs() };
        let rot = (4.0f64).to_radians() * (-((t - 1.7) / 0.1).powi(2)).exp();
        (pos, rot)
    });
    let m = tracking(&tr, 0.5, &SPEC).unwrap();
    assert!((m.max_pos - 0.003).abs() < 1e-9, "{}", m.max_pos);
    assert!(((m.max_pos_at - 0.25) % 0.5).abs() < 1e-9);
    assert!((m.max_rot.to_degrees() - 4.0).abs() < 1e-9);
    assert!((m.max_rot_at - 1.7).abs() < 1e-9);
    assert!(m.pass);
    let strict = TrackingSpec { max_pos: 0.0029, max_rot_deg: 5.0 };
    assert!(!tracking(&tr, 0.5, &strict).unwrap().pass);
    let strict = TrackingSpec { max_pos: 0.005, max_rot_deg: 3.9 };
    assert!(!tracking(&tr, 0.5, &strict).unwrap().pass);
    // Without the settling time the start spike counts.
    assert!(!tracking(&tr, 0.0, &SPEC).unwrap().pass);
    // A NaN after settling fails.
    let bad = errors(1001, 1e-3, |t| (if t > 0.8 { f64::NAN } else { 0.0 }, 0.0));
    assert!(!tracking(&bad, 0.5, &SPEC).unwrap().pass);
    // A mapping anchored after the settling time leaves part of the run unmeasured.
    let late = Errors { anchored_at: 0.6, ..errors(1001, 1e-3, |_| (0.0, 0.0)) };
    assert!(tracking(&late, 0.5, &SPEC).is_err());
}

const CYL: Region = Region { shape: 1, center: [0.357, 0.0, 0.182], axis: [0.0, 0.0, 1.0], radius: 0.010 };

/// A point at radius `r` (m) from the cylinder's axis, at angle 30 deg, height z.
fn at(r: f64, z: f64) -> [f64; 3] {
    let a = 30f64.to_radians();
    [0.357 + r * a.cos(), r * a.sin(), z]
}

#[test]
fn region_distances_are_the_closed_forms() {
    assert_eq!(CYL.outside(at(0.004, 0.5)), 0.0);
    assert!((CYL.outside(at(0.015, -3.0)) - 0.005).abs() < 1e-15);
    let circle = Region { shape: 2, center: [0.357, 0.0, 0.160], axis: [0.0, 0.0, 1.0], radius: 0.020 };
    assert_eq!(circle.outside(at(0.019, 0.182)), 0.0);
    assert!((circle.outside(at(0.030, 0.182)) - 0.010).abs() < 1e-15, "beyond the rim");
    assert!((circle.outside(at(0.010, 0.157)) - 0.003).abs() < 1e-15, "below the floor");
    assert!((circle.outside(at(0.024, 0.157)) - 0.005).abs() < 1e-15, "3-4-5 beyond the rounded rim");
    // A tilted axis: the distance is measured perpendicular to it.
    let s = 0.5f64.sqrt();
    let tilted = Region { shape: 1, center: [0.0; 3], axis: [s, 0.0, s], radius: 0.01 };
    assert!((tilted.outside([0.0, 0.03, 0.0]) - 0.02).abs() < 1e-15);
}

fn decay(tau: f64, d0: f64, bump: Option<(f64, f64)>) -> Trace {
    // The mapped point starts d0 beyond the cylinder and comes in as exp(-t / tau); the
    // controller's penetration output is the same distance.
    trace(3001, 1e-3, move |t| {
        let mut d = d0 * (-t / tau).exp();
        if let Some((at, h)) = bump {
            d += h * (-((t - at) / 0.02).powi(2)).exp();
        }
        let p = at(0.010 + d, 0.182);
        vec![
            (signals::PENETRATION, d),
            (signals::CONTACT, f64::from(u8::from(d > 0.0))),
            (signals::X_SD[0], p[0]),
            (signals::X_SD[1], p[1]),
            (signals::X_SD[2], p[2]),
            // The walls' energy: a 2 mJ bump at t = 1 s on a slow loss of 1 mJ per second.
            (signals::ENERGY, 0.002 * (-((t - 1.0) / 0.05).powi(2)).exp() - 0.001 * t),
        ]
    })
}

#[test]
fn boundary_reached_at_the_analytic_time_and_kept() {
    let spec = BoundarySpec { reach_within: 2.0, tolerance: 0.0005, start_outside: 0.003 };
    let b = boundary(&decay(0.2, 0.005, None), 0.5, &CYL, &spec).unwrap();
    // d0 e^{-t/tau} = tol at t = tau ln(d0 / tol) = 0.2 ln 10, on the 1 ms grid.
    let t = 0.2 * 10f64.ln();
    let reached = b.reached_at.unwrap();
    assert!(reached >= t && reached < t + 1e-3 + 1e-12, "{reached} vs {t}");
    assert!((b.start_penetration - 0.005).abs() < 1e-12);
    assert!(b.kept && b.pass);
    assert!(b.max_after <= 0.0005);
    assert!((b.max_after_settle - 0.005 * (-0.5f64 / 0.2).exp()).abs() < 1e-12, "the value at t = 0.5 s");
    assert!((b.max_outside_after - b.max_after).abs() < 1e-12, "geometry and penetration agree");
    // The largest energy: the bump's peak 2 mJ less the 1 mJ lost by t = 1 s, just before it
    // (d/dt = 0 at t = 1 - 0.05^2 * 0.001 / (2 * 0.002)); at the end, 3 s of loss.
    let t_peak = 1.0 - 0.05f64.powi(2) * 0.001 / (2.0 * 0.002);
    let peak = 0.002 * (-((t_peak - 1.0) / 0.05f64).powi(2)).exp() - 0.001 * t_peak;
    // On the 1 ms grid: within the bump's change over a tick of its peak.
    assert!(b.energy_max <= peak && peak - b.energy_max < 2e-7, "{} vs {peak}", b.energy_max);
    assert!((b.energy_end + 0.003).abs() < 1e-12, "{}", b.energy_end);
    // Leaving again later: not kept.
    let out = boundary(&decay(0.2, 0.005, Some((2.5, 0.002))), 0.5, &CYL, &spec).unwrap();
    assert!(out.reached_at.is_some() && !out.kept && !out.pass);
    // Too slow: reached after reach_within.
    let slow = boundary(&decay(1.0, 0.005, None), 0.5, &CYL, &spec).unwrap();
    assert!(slow.reached_at.unwrap() > 2.0 && !slow.pass);
    // Starting inside is not the paper's experiment.
    let inside = boundary(&decay(0.2, 0.0004, None), 0.5, &CYL, &spec).unwrap();
    assert!(!inside.pass);
}

/// A scenario with these controller settings and the paper's tracking bounds.
fn scenario(settings: &[(&str, cosim::Value)]) -> cosim::Scenario {
    cosim::Scenario {
        name: "synthetic".into(),
        title: String::new(),
        figure: None,
        system: "system.json".into(),
        grid: cosim::Grid { start: 0.0, stop: 1.0, step: 1e-3 },
        init: cosim::Init::Propagate,
        settings: settings
            .iter()
            .map(|(v, x)| cosim::Setting { component: "controller".into(), variable: (*v).into(), value: *x })
            .collect(),
        metrics: cosim::scenario::MetricsSpec {
            settle: 0.5,
            tracking: Some(SPEC),
            boundary: None,
            fixture: None,
            contact: None,
        },
        plots: Vec::new(),
    }
}

/// Rz(a) as row-major entries.
fn rz(a: f64) -> [f64; 9] {
    let (s, c) = a.sin_cos();
    [c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0]
}

fn mul(a: &[f64; 9], b: &[f64; 9]) -> [f64; 9] {
    std::array::from_fn(|k| (0..3).map(|j| a[(k / 3) * 3 + j] * b[j * 3 + k % 3]).sum())
}

/// Plants whose stick slides along x and turns about the base z at 0.3 rad/s, and a slave that
/// sits 2 mm along y and 0.01 rad about its own x from the closed-form target
/// `x_sr + G_p (x_m - x_mr)`, `Rz(G_r theta) R_sr` (both orientation modes give that target for
/// a turn about the base z), the controller enabled from row 3 (`mode` as given after).
fn plants(gp: f64, mode_after: impl Fn(usize) -> f64) -> Trace {
    let mut names = vec!["controller.mode".to_owned()];
    for (c, n) in [("master_arm", 3), ("master_arm", 9), ("chula3", 3), ("chula3", 9)] {
        let v = if n == 3 { "x" } else { "R" };
        names.extend((1..=n).map(|i| format!("{c}.{v}[{i}]")));
    }
    let mut t = Trace::with_capacity(std::iter::once("time".to_owned()).chain(names).collect(), 1001);
    // The homes' orientations: the stick along -x (RotY(-90 deg)), the tool down (RotX(180 deg)).
    let rm0 = [0.0, 0.0, -1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0];
    let rs0 = [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0];
    let (s, c) = 0.01f64.sin_cos();
    let tilt = [1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c];
    let (xm0, xs0) = ([0.425, 0.010, 0.0], [0.357, 0.0, 0.182]);
    for k in 0..1001 {
        let time = k as f64 * 1e-3;
        let off = (k as f64 - 2.0).max(0.0) * 1e-3;
        let mode = if k < 3 { 0.0 } else { mode_after(k) };
        let xm = [xm0[0] + 0.01 * off, xm0[1], xm0[2]];
        let rm = mul(&rz(0.3 * off), &rm0);
        let (xs, rs) = if k <= 2 {
            (xs0, rs0)
        } else {
            ([xs0[0] + gp * 0.01 * off, xs0[1] + 0.002, xs0[2]], mul(&mul(&rz(gp * 0.3 * off), &rs0), &tilt))
        };
        let row: Vec<f64> = [time, mode].into_iter().chain(xm).chain(rm).chain(xs).chain(rs).collect();
        t.push(row);
    }
    t
}

#[test]
fn true_pose_errors_map_the_stick_as_the_controller_does_in_both_modes() {
    use cosim::Value;
    for gp in [0.5, 2.0] {
        for mode in [None, Some(1), Some(2)] {
            let mut settings = vec![("Gp", Value::Real(gp))];
            settings.extend(mode.map(|m| ("orientation_mode", Value::Integer(m))));
            let s = scenario(&settings);
            let e = cosim::truth::errors(&plants(gp, |_| 1.0), &s).unwrap();
            assert_eq!(e.anchored_at, 0.002, "the poses the first enabled tick read");
            assert!(e.pos[..3].iter().chain(&e.rot[..3]).all(|&x| x == 0.0), "nothing before the anchor");
            for k in 3..e.time.len() {
                assert!((e.pos[k] - 0.002).abs() < 1e-12, "G_p {gp}, mode {mode:?}, row {k}: {}", e.pos[k]);
                assert!((e.rot[k] - 0.01).abs() < 1e-9, "G_p {gp}, mode {mode:?}, row {k}: {}", e.rot[k]);
            }
            let m = tracking(&e, 0.5, &SPEC).unwrap();
            assert!((m.max_pos - 0.002).abs() < 1e-12 && m.pass);
        }
    }
    // A controller that leaves enabled mode re-anchors: refused, not mis-measured.
    let s = scenario(&[("Gp", Value::Real(2.0))]);
    let err = cosim::truth::errors(&plants(2.0, |k| if k > 600 { 2.0 } else { 1.0 }), &s).unwrap_err();
    assert!(err.to_string().contains("leaves enabled mode"), "{err}");
    // A G_r set apart from G_p is the one used.
    let s = scenario(&[("Gp", Value::Real(2.0)), ("Gr_follows_Gp", Value::Boolean(false)), ("Gr", Value::Real(1.0))]);
    let e = cosim::truth::errors(&plants(2.0, |_| 1.0), &s).unwrap();
    // Off by the missing turn, (G_p - G_r) 0.3 rad/s over 0.998 s (and the 0.01 rad tilt).
    assert!((e.rot[1000] - 0.3 * 0.998).abs() < 1e-3, "{}", e.rot[1000]);
}

/// A table pressed from 1 s on: the tool falls onto it at 0.1 m/s, bounces off for 50 ms at
/// 1.1 s, then the force settles at 5 N + 0.1 sin(2 pi 10 t) (the hand 5 N).
fn pressing(kf: f64) -> (Trace, cosim::Scenario) {
    use cosim::contact::signals as c;
    let tr = trace(3001, 1e-3, |t| {
        let touching = t >= 1.0 && !(1.1..1.15).contains(&t);
        let f = if touching { 5.0 / kf + 0.1 * (std::f64::consts::TAU * 10.0 * t).sin() } else { 0.0 };
        let z = if t < 1.0 { 0.150 + 0.1 * (1.0 - t) } else { 0.150 };
        vec![
            (c::CONTACT_F[0], 0.3),
            (c::CONTACT_F[1], 0.0),
            (c::CONTACT_F[2], f),
            (c::CONTACT, f64::from(u8::from(touching))),
            (c::HAND_F[0], 0.0),
            (c::HAND_F[1], 0.0),
            (c::HAND_F[2], -5.0),
            (c::TOOL[0], 0.4),
            (c::TOOL[1], 0.0),
            (c::TOOL[2], z),
            (c::ENERGY, -1e-4 * (t - 2.0).max(0.0)),
        ]
    });
    let mut s = scenario(&[("Kf", cosim::Value::Real(kf))]);
    for (k, a) in [0.0, 0.0, 1.0].into_iter().enumerate() {
        s.settings.push(cosim::Setting {
            component: "chula3".into(),
            variable: format!("env[1].axis[{}]", k + 1),
            value: cosim::Value::Real(a),
        });
    }
    (tr, s)
}

#[test]
fn contact_metrics_are_the_closed_forms() {
    let spec = cosim::scenario::ContactSpec { from: 2.0, tolerance: 0.1, oscillation: 0.05, bounce_within: Some(0.2) };
    for kf in [1.0, 2.0] {
        let (tr, s) = pressing(kf);
        let c = cosim::contact::evaluate(&tr, &s, &spec).unwrap();
        // Whole periods of the sine from 2 s: mean 5 / Kf, standard deviation 0.1 / sqrt 2.
        assert!((c.force - 5.0 / kf).abs() < 1e-3, "{c:?}");
        assert!((c.sd - 0.1 / 2f64.sqrt()).abs() < 1e-3, "{c:?}");
        assert!((c.hand - 5.0).abs() < 1e-12 && c.kf == kf && c.error.abs() < 1e-3, "{c:?}");
        assert_eq!(c.first_touch, Some(1.0));
        assert!((c.impact_speed - 0.1).abs() < 1e-9, "{c:?}");
        assert!((c.bouncing - 0.149).abs() < 1e-9, "{c:?}");
        assert!((c.peak - (5.0 / kf + 0.1)).abs() < 1e-3 && c.off == 0.0, "{c:?}");
        assert!((c.least_energy + 1e-4).abs() < 1e-9, "{c:?}");
        assert!(c.pass, "{c:?}");
    }
    // Bouncing longer than allowed, or oscillating more: it fails.
    let (tr, s) = pressing(1.0);
    let strict = cosim::scenario::ContactSpec { bounce_within: Some(0.1), ..spec };
    assert!(!cosim::contact::evaluate(&tr, &s, &strict).unwrap().pass);
    let steady = cosim::scenario::ContactSpec { oscillation: 0.01, ..spec };
    assert!(!cosim::contact::evaluate(&tr, &s, &steady).unwrap().pass);
}
