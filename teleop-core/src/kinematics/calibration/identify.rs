//! Identification of a calibration from measured poses: Gauss-Newton least squares on the
//! pose residuals, the model's parameter Jacobian by central differences, each step solved by
//! SVD with the directions the measurements do not see left alone.

use super::{Chula3Calibration, Chula3Lengths, MasterCalibration};
use crate::kinematics::{Chula3, MasterArm};
use crate::math::{rotation_angle, so3_log, Pose};
use nalgebra::{DMatrix, DVector};

/// One measurement: the joints the encoders read and the pose an external instrument measured
/// (the stick's or the tool's, in the arm's base frame).
#[derive(Clone, Copy, Debug)]
pub struct PoseSample {
    /// Joint values from the encoders (the master's `q`; the Chula III's DH joints from its
    /// actuator angles through the five-bar).
    pub q: [f64; 6],
    /// The measured pose.
    pub pose: Pose,
}

/// How far a model's poses are from measured ones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Residuals {
    /// RMS position residual, m.
    pub rms_position: f64,
    /// Largest position residual, m.
    pub max_position: f64,
    /// RMS rotation residual (the angle between the rotations), rad.
    pub rms_rotation: f64,
    /// Largest rotation residual, rad.
    pub max_rotation: f64,
}

impl Residuals {
    /// The residuals of `model` (joints to pose) at the measured `samples`.
    pub fn of(samples: &[PoseSample], model: impl Fn(&[f64; 6]) -> Pose) -> Self {
        let (pos, rot): (Vec<f64>, Vec<f64>) = samples
            .iter()
            .map(|s| {
                let m = model(&s.q);
                ((s.pose.p - m.p).norm(), rotation_angle(&s.pose.r, &m.r))
            })
            .unzip();
        let rms = |v: &[f64]| (v.iter().map(|e| e * e).sum::<f64>() / v.len().max(1) as f64).sqrt();
        let max = |v: &[f64]| v.iter().fold(0.0_f64, |m, e| m.max(*e));
        Residuals { rms_position: rms(&pos), max_position: max(&pos), rms_rotation: rms(&rot), max_rotation: max(&rot) }
    }
}

/// A model fitted to measured poses.
#[derive(Clone, Debug, PartialEq)]
pub struct Fit {
    /// The parameters found.
    pub params: Vec<f64>,
    /// The residuals at the samples fitted.
    pub residuals: Residuals,
    /// How many parameter directions the measurements determine.
    pub rank: usize,
    /// Gauss-Newton iterations taken.
    pub iterations: usize,
}

/// Rotation residuals count as `LENGTH_SCALE` metres per radian (an arm's size): a tenth of a
/// degree weighs as much as half a millimetre.
const LENGTH_SCALE: f64 = 0.3;
/// Singular values below this fraction of the largest are directions the data do not see. Not
/// much smaller: two parameters that act alike exactly (the master's rod twist and joint 4's
/// zero turn about one axis) leave a singular value at the level of the differences' rounding
/// (1e-6 of the largest here), and a step along it would be noise divided by noise.
const RANK_TOLERANCE: f64 = 1e-4;
/// Step of the central differences (parameters are lengths in m and angles in rad of 1e-3).
const FD_STEP: f64 = 1e-7;

fn residual(model: &Pose, measured: &Pose) -> [f64; 6] {
    let dp = measured.p - model.p;
    // The rotation vector by the controller's own log (exact at small angles, where an arccos
    // of a trace rounded beyond 1 would be NaN).
    let dr = so3_log(&(measured.r * model.r.inverse())) * LENGTH_SCALE;
    [dp.x, dp.y, dp.z, dr.x, dr.y, dr.z]
}

fn residuals(samples: &[PoseSample], x: &[f64], model: &impl Fn(&[f64], &[f64; 6]) -> Pose) -> DVector<f64> {
    DVector::from_iterator(samples.len() * 6, samples.iter().flat_map(|s| residual(&model(x, &s.q), &s.pose)))
}

/// The parameters (`n` of them, starting from zero) that make `model(params, q)` fit the
/// measured `samples` best in the least-squares sense (positions in m, rotations weighed at
/// 0.3 m/rad), and how well they fit.
///
/// # Example
///
/// ```
/// use teleop_core::kinematics::calibration::{identify, PoseSample};
/// use teleop_core::math::{Pose, Rot3, Vec3};
///
/// // A point on a rod of unknown extra length `x[0]` along a turning joint.
/// let model = |x: &[f64], q: &[f64; 6]| Pose {
///     p: Rot3::from_axis_angle(&Vec3::z_axis(), q[0]) * Vec3::new(0.5 + x[0], 0.0, 0.0),
///     r: Rot3::from_axis_angle(&Vec3::z_axis(), q[0]),
/// };
/// let truth = [0.002];
/// let samples: Vec<_> = (0..5)
///     .map(|k| {
///         let q = [0.3 * k as f64, 0.0, 0.0, 0.0, 0.0, 0.0];
///         PoseSample { q, pose: model(&truth, &q) }
///     })
///     .collect();
/// let fit = identify(&samples, 1, model);
/// assert!((fit.params[0] - 0.002).abs() < 1e-9 && fit.residuals.max_position < 1e-9);
/// ```
pub fn identify(samples: &[PoseSample], n: usize, model: impl Fn(&[f64], &[f64; 6]) -> Pose) -> Fit {
    let mut x = vec![0.0; n];
    let mut r = residuals(samples, &x, &model);
    let (mut rank, mut iterations) = (0, 0);
    for _ in 0..20 {
        iterations += 1;
        // d r / d x: the residual falls as the model moves toward the measurement.
        let mut jac = DMatrix::zeros(r.len(), n);
        for j in 0..n {
            let (mut up, mut down) = (x.clone(), x.clone());
            up[j] += FD_STEP;
            down[j] -= FD_STEP;
            let d = (residuals(samples, &up, &model) - residuals(samples, &down, &model)) / (2.0 * FD_STEP);
            jac.set_column(j, &d);
        }
        // Bounded: a model that gives NaN ends the fit instead of looping in the SVD.
        let Some(svd) = jac.try_svd(true, true, f64::EPSILON, 200) else { break };
        let largest = svd.singular_values.max();
        rank = svd.singular_values.iter().filter(|s| **s > RANK_TOLERANCE * largest).count();
        let Ok(step) = svd.solve(&(-&r), RANK_TOLERANCE * largest) else { break };
        for (xi, s) in x.iter_mut().zip(step.iter()) {
            *xi += s;
        }
        let next = residuals(samples, &x, &model);
        if !next.iter().all(|v| v.is_finite()) {
            for (xi, s) in x.iter_mut().zip(step.iter()) {
                *xi -= s;
            }
            break;
        }
        r = next;
        if step.amax() < 1e-12 {
            break;
        }
    }
    Fit { residuals: Residuals::of(samples, |q| model(&x, q)), params: x, rank, iterations }
}

impl MasterCalibration {
    /// Number of parameters: `d_error` then `zero_offset`.
    pub const PARAMETERS: usize = 12;

    /// The calibration of the parameter vector `x` (`d_error` then `zero_offset`).
    pub fn from_parameters(x: &[f64]) -> Self {
        MasterCalibration { d_error: core::array::from_fn(|i| x[i]), zero_offset: core::array::from_fn(|i| x[6 + i]) }
    }

    /// The calibration of `nominal` that fits the stick poses measured at `samples`, and how
    /// well it fits.
    pub fn identify(nominal: &MasterArm, samples: &[PoseSample]) -> (Self, Fit) {
        let fit = identify(samples, Self::PARAMETERS, |x, q| nominal.calibrated(&Self::from_parameters(x)).forward(q));
        (Self::from_parameters(&fit.params), fit)
    }
}

impl Chula3Calibration {
    /// Number of parameters: the four lengths, then `zero_offset`.
    pub const PARAMETERS: usize = 10;

    /// The calibration of the parameter vector `x` (the lengths' errors in the order of
    /// [`Chula3Lengths::to_array`], then `zero_offset`).
    pub fn from_parameters(x: &[f64]) -> Self {
        Chula3Calibration {
            length_error: Chula3Lengths::from_array(core::array::from_fn(|i| x[i])),
            zero_offset: core::array::from_fn(|i| x[4 + i]),
        }
    }

    /// The calibration of `nominal` that fits the tool poses measured at `samples` (DH joints),
    /// and how well it fits.
    pub fn identify(nominal: &Chula3, samples: &[PoseSample]) -> (Self, Fit) {
        let fit = identify(samples, Self::PARAMETERS, |x, q| nominal.calibrated(&Self::from_parameters(x)).forward(q));
        (Self::from_parameters(&fit.params), fit)
    }
}
