//! The paper's figures of merit: tracking errors (`|x_sd - x_s|` and the angle between `R_sd`
//! and `R_s`) from the plants' true poses ([`crate::truth`]), the virtual boundary from the
//! controller's outputs (`wall.penetration`, `wall.contact`, and `x_sd` against the boundary's
//! geometry as the scenario sets it), and the walls' passivity observer (`wall.energy`, > 0: the
//! walls gave the stick energy).

use crate::error::{Error, Result};
use crate::scenario::{BoundarySpec, FixtureSpec, MetricsSpec, Scenario, TrackingSpec};
use crate::trace::Trace;
use crate::truth::{self, Errors};

/// Column names of the controller's outputs the metrics read.
pub mod signals {
    /// The controller's own translation error |x_sd - x_s| (from its encoders), m.
    pub const ERR_POS: &str = "controller.err.pos";
    /// The controller's own orientation error, rad.
    pub const ERR_ROT: &str = "controller.err.rot";
    /// Deepest wall penetration, slave workspace, m.
    pub const PENETRATION: &str = "controller.wall.penetration";
    /// The stick is beyond a wall.
    pub const CONTACT: &str = "controller.wall.contact";
    /// Energy the walls gave the stick, J.
    pub const ENERGY: &str = "controller.wall.energy";
    /// Desired slave position (the mapped stick point), m.
    pub const X_SD: [&str; 3] = ["controller.x_sd[1]", "controller.x_sd[2]", "controller.x_sd[3]"];
    /// Slave tool position, m.
    pub const X_S: [&str; 3] = ["controller.x_s[1]", "controller.x_s[2]", "controller.x_s[3]"];
    /// Master stick position, m.
    pub const X_M: [&str; 3] = ["controller.x_m[1]", "controller.x_m[2]", "controller.x_m[3]"];
    /// The stick's image in the slave's workspace (the target before the walls), m.
    pub const X_MAPPED: [&str; 3] = ["controller.x_mapped[1]", "controller.x_mapped[2]", "controller.x_mapped[3]"];
    /// The walls' proxy, m.
    pub const PROXY: [&str; 3] = ["controller.wall.proxy[1]", "controller.wall.proxy[2]", "controller.wall.proxy[3]"];
    /// The Chula III tool's true position (the plant's), m.
    pub const SLAVE_TRUE: [&str; 3] = ["chula3.x[1]", "chula3.x[2]", "chula3.x[3]"];
}

/// Tracking over the run after the settling time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tracking {
    /// Max translation error, m, and when.
    pub max_pos: f64,
    /// Time of `max_pos`, s.
    pub max_pos_at: f64,
    /// Max orientation error, rad.
    pub max_rot: f64,
    /// Time of `max_rot`, s.
    pub max_rot_at: f64,
    /// Both below the scenario's bounds.
    pub pass: bool,
}

/// The virtual-boundary run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Boundary {
    /// Largest penetration in the first 10 ms (how far beyond the boundary the run starts), m.
    pub start_penetration: f64,
    /// First time the penetration is within the tolerance, s.
    pub reached_at: Option<f64>,
    /// From then on, it stays within the tolerance.
    pub kept: bool,
    /// Max penetration from `reached_at` on (the controller's `wall.penetration`), m.
    pub max_after: f64,
    /// Max penetration after the settling time (the stick resting against the grip), m.
    pub max_after_settle: f64,
    /// Max distance of `x_sd` outside the boundary after `reached_at`, from the geometry, m.
    pub max_outside_after: f64,
    /// Share of the time after `reached_at` with `wall.contact` true.
    pub contact_share: f64,
    /// Largest energy the walls gave the stick over the run, J (0 if they only took).
    pub energy_max: f64,
    /// The walls' energy at the end of the run, J.
    pub energy_end: f64,
    /// Started outside, reached in time, kept.
    pub pass: bool,
}

/// A fixture run: where the slave (the plant's true tool point) is held, where the stick goes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fixture {
    /// Farthest the slave is from the allowed region (off a guide) from `from` on, m.
    pub slave_outside: f64,
    /// First time the slave is within `reach.tolerance` of the region, s (if checked).
    pub reached_at: Option<f64>,
    /// Median distance of the stick's image beyond the region from `from` on, m.
    pub master_penetration: f64,
    /// The slave's angle swept about the region's axis over the stick image's, from `from` on.
    pub progress: f64,
    /// Every checked criterion holds.
    pub pass: bool,
}

/// The metrics of one run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Outcome {
    /// If the scenario checks tracking.
    pub tracking: Option<Tracking>,
    /// If the scenario checks a boundary.
    pub boundary: Option<Boundary>,
    /// If the scenario checks a fixture.
    pub fixture: Option<Fixture>,
    /// If the scenario checks a contact.
    pub contact: Option<crate::contact::Contact>,
}

impl Outcome {
    /// Every checked criterion holds.
    pub fn pass(&self) -> bool {
        self.tracking.is_none_or(|t| t.pass)
            && self.boundary.is_none_or(|b| b.pass)
            && self.fixture.is_none_or(|f| f.pass)
            && self.contact.is_none_or(|c| c.pass)
    }
}

/// The allowed region of a boundary scenario (the controller's `wall.*` parameters).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Region {
    /// 1 cylinder (inside allowed), 2 circular area in a plane (inside the cylinder over the
    /// circle and on the normal's side of the plane); the guides 6 line segment (half-length
    /// `radius`), 7 circle, 8 plane, 9 disc (allowed: on them).
    pub shape: i32,
    /// A point of the axis / the circle's centre, m.
    pub center: [f64; 3],
    /// Unit axis / plane normal.
    pub axis: [f64; 3],
    /// Radius, m.
    pub radius: f64,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

impl Region {
    /// The region a scenario's controller parameters describe.
    pub fn of(s: &Scenario) -> Result<Region> {
        let v = |n: &str| s.real("controller", n);
        let shape = v("wall.shape")? as i32;
        let center = [v("wall.center[1]")?, v("wall.center[2]")?, v("wall.center[3]")?];
        let a = [v("wall.axis[1]")?, v("wall.axis[2]")?, v("wall.axis[3]")?];
        let n = dot(a, a).sqrt();
        if n.is_nan() || n <= 0.0 {
            return Err(Error::Spec(format!("scenario `{}`: wall.axis is zero", s.name)));
        }
        if ![1, 2, 6, 7, 8, 9].contains(&shape) {
            return Err(Error::Spec(format!(
                "scenario `{}`: boundary metrics know wall.shape 1, 2 and 6 to 9",
                s.name
            )));
        }
        Ok(Region { shape, center, axis: a.map(|x| x / n), radius: v("wall.radius")? })
    }

    /// Distance of `p` outside the region (0 inside; from a guide's set), m.
    pub fn outside(&self, p: [f64; 3]) -> f64 {
        let d = [p[0] - self.center[0], p[1] - self.center[1], p[2] - self.center[2]];
        let h = dot(d, self.axis);
        let radial = [d[0] - h * self.axis[0], d[1] - h * self.axis[1], d[2] - h * self.axis[2]];
        let rho = dot(radial, radial).sqrt();
        match self.shape {
            // The line along the axis: the radial distance, and beyond its ends the overshoot.
            6 => rho.hypot((h.abs() - self.radius).max(0.0)),
            7 => (rho - self.radius).hypot(h),
            8 => h.abs(),
            9 => (rho - self.radius).max(0.0).hypot(h),
            _ => {
                let below = if self.shape == 2 { (-h).max(0.0) } else { 0.0 };
                (rho - self.radius).max(0.0).hypot(below)
            }
        }
    }

    /// The angle of `p` about the region's axis, rad (from an arbitrary fixed zero).
    fn angle(&self, p: [f64; 3]) -> f64 {
        let a = self.axis;
        let e = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let u = [a[1] * e[2] - a[2] * e[1], a[2] * e[0] - a[0] * e[2], a[0] * e[1] - a[1] * e[0]];
        let v = [a[1] * u[2] - a[2] * u[1], a[2] * u[0] - a[0] * u[2], a[0] * u[1] - a[1] * u[0]];
        let d = [p[0] - self.center[0], p[1] - self.center[1], p[2] - self.center[2]];
        dot(d, v).atan2(dot(d, u))
    }

    /// The outline in the x-y plane, mm (circles, a segment; none for the plane).
    pub fn outline_xy(&self) -> Vec<(f64, f64)> {
        let mm = |x: f64, y: f64| (1e3 * x, 1e3 * y);
        match self.shape {
            6 => [-1.0, 1.0]
                .iter()
                .map(|s| {
                    mm(self.center[0] + s * self.radius * self.axis[0], self.center[1] + s * self.radius * self.axis[1])
                })
                .collect(),
            8 => Vec::new(),
            _ => (0..=180)
                .map(|k| {
                    let a = k as f64 * std::f64::consts::TAU / 180.0;
                    mm(self.center[0] + self.radius * a.cos(), self.center[1] + self.radius * a.sin())
                })
                .collect(),
        }
    }
}

fn after(time: &[f64], from: f64) -> usize {
    time.iter().position(|&t| t >= from - 1e-12).unwrap_or(time.len())
}

/// The max of `v[from..]` and its index.
fn max_from(v: &[f64], from: usize) -> (f64, usize) {
    v.iter().enumerate().skip(from).fold((0.0, from), |(m, i), (k, &x)| if x > m { (x, k) } else { (m, i) })
}

/// Tracking metrics of the errors `e` after `settle` seconds.
pub fn tracking(e: &Errors, settle: f64, spec: &TrackingSpec) -> Result<Tracking> {
    let (time, pos, rot) = (&e.time, &e.pos, &e.rot);
    let t0 = time.first().copied().unwrap_or(0.0);
    let start = after(time, t0 + settle);
    if start >= time.len() {
        return Err(Error::Spec(format!("the run is shorter than the settling time {settle} s")));
    }
    if e.anchored_at > t0 + settle {
        return Err(Error::Spec(format!(
            "the mapping anchors at {} s, after the settling time {settle} s",
            e.anchored_at
        )));
    }
    let (max_pos, ip) = max_from(pos, start);
    let (max_rot, ir) = max_from(rot, start);
    let finite = pos[start..].iter().chain(&rot[start..]).all(|x| x.is_finite());
    Ok(Tracking {
        max_pos,
        max_pos_at: time[ip],
        max_rot,
        max_rot_at: time[ir],
        pass: finite && max_pos < spec.max_pos && max_rot < spec.max_rot_deg.to_radians(),
    })
}

/// Boundary metrics: where the penetration first falls within the tolerance, and whether
/// it stays there to the end.
pub fn boundary(trace: &Trace, settle: f64, region: &Region, spec: &BoundarySpec) -> Result<Boundary> {
    let time = trace.column("time")?;
    let pen = trace.column(signals::PENETRATION)?;
    let contact = trace.column(signals::CONTACT)?;
    let energy = trace.column(signals::ENERGY)?;
    let xs: Vec<Vec<f64>> = signals::X_SD.iter().map(|n| trace.column(n)).collect::<Result<_>>()?;
    let t0 = time.first().copied().unwrap_or(0.0);
    let early = after(&time, t0 + 0.010).max(1).min(pen.len());
    let start_penetration = pen[..early].iter().copied().fold(0.0, f64::max);
    let reached = pen.iter().position(|&p| p <= spec.tolerance);
    let (kept, max_after, max_outside_after, contact_share) = match reached {
        None => (false, f64::NAN, f64::NAN, f64::NAN),
        Some(k) => {
            let (max_after, _) = max_from(&pen, k);
            let outside = (k..time.len()).map(|i| region.outside([xs[0][i], xs[1][i], xs[2][i]])).fold(0.0, f64::max);
            let share = contact[k..].iter().filter(|&&c| c != 0.0).count() as f64 / (time.len() - k) as f64;
            (max_after <= spec.tolerance, max_after, outside, share)
        }
    };
    let reached_at = reached.map(|k| time[k]);
    let (max_after_settle, _) = max_from(&pen, after(&time, t0 + settle));
    let pass =
        start_penetration >= spec.start_outside && reached_at.is_some_and(|t| t <= t0 + spec.reach_within) && kept;
    Ok(Boundary {
        start_penetration,
        reached_at,
        kept,
        max_after,
        max_after_settle,
        max_outside_after,
        contact_share,
        energy_max: energy.iter().copied().fold(0.0, f64::max),
        energy_end: energy.last().copied().unwrap_or(0.0),
        pass,
    })
}

/// The angle swept along `points` about the region's axis, rad (unwrapped).
fn swept(region: &Region, points: impl Iterator<Item = [f64; 3]>) -> f64 {
    let mut last: Option<f64> = None;
    let mut total = 0.0;
    for p in points {
        let a = region.angle(p);
        if let Some(l) = last {
            let mut d = a - l;
            d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
            total += d;
        }
        last = Some(a);
    }
    total
}

/// Fixture metrics: the slave (the plant's true tool point) against the region from `from`
/// on, when it first gets there, the stick image's penetration, the progress about the axis.
pub fn fixture(trace: &Trace, region: &Region, spec: &FixtureSpec) -> Result<Fixture> {
    let time = trace.column("time")?;
    let cols = |names: [&str; 3]| -> Result<Vec<Vec<f64>>> { names.iter().map(|n| trace.column(n)).collect() };
    let (slave, image) = (cols(signals::SLAVE_TRUE)?, cols(signals::X_MAPPED)?);
    let at = |c: &Vec<Vec<f64>>, i: usize| [c[0][i], c[1][i], c[2][i]];
    let t0 = time.first().copied().unwrap_or(0.0);
    let from = after(&time, t0 + spec.from);
    if from >= time.len() {
        return Err(Error::Spec(format!("the run ends before the fixture metrics' start {} s", spec.from)));
    }
    let slave_outside = (from..time.len()).map(|i| region.outside(at(&slave, i))).fold(0.0, f64::max);
    let reached_at = spec
        .reach
        .and_then(|r| (0..time.len()).find(|&i| region.outside(at(&slave, i)) <= r.tolerance).map(|i| time[i]));
    let mut depths: Vec<f64> = (from..time.len()).map(|i| region.outside(at(&image, i))).collect();
    depths.sort_by(f64::total_cmp);
    let master_penetration = depths[depths.len() / 2];
    let image_swept = swept(region, (from..time.len()).map(|i| at(&image, i)));
    let progress = match image_swept.abs() > 1e-9 {
        true => swept(region, (from..time.len()).map(|i| at(&slave, i))) / image_swept,
        false => 1.0,
    };
    let finite = slave_outside.is_finite() && master_penetration.is_finite();
    let pass = finite
        && slave_outside <= spec.slave_within
        && spec.reach.is_none_or(|r| reached_at.is_some_and(|t| t <= t0 + r.within))
        && spec.penetration.is_none_or(|p| (master_penetration - p.force / p.k1).abs() <= p.tolerance * p.force / p.k1)
        && spec.progress.is_none_or(|p| progress >= p);
    Ok(Fixture { slave_outside, reached_at, master_penetration, progress, pass })
}

/// Every metric the scenario asks for.
pub fn evaluate(trace: &Trace, scenario: &Scenario) -> Result<Outcome> {
    let m: &MetricsSpec = &scenario.metrics;
    let tracking = match &m.tracking {
        None => None,
        Some(t) => Some(tracking(&truth::errors(trace, scenario)?, m.settle, t)?),
    };
    let boundary = match &m.boundary {
        None => None,
        Some(b) => Some(boundary(trace, m.settle, &Region::of(scenario)?, b)?),
    };
    let fixture = match &m.fixture {
        None => None,
        Some(f) => Some(fixture(trace, &Region::of(scenario)?, f)?),
    };
    let contact = match &m.contact {
        None => None,
        Some(c) => Some(crate::contact::evaluate(trace, scenario, c)?),
    };
    Ok(Outcome { tracking, boundary, fixture, contact })
}
