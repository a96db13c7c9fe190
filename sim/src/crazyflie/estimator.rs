//! The on-board position estimate and the Kalman filter's position variances, as far as the
//! station can see them (`stateEstimateZ.x/y/z`, `kalman.varPX/varPY/varPZ`): what the
//! station's pre-flight gate waits on before it arms a drone.
//!
//! The estimate keeps the fixed pull of [`super::EXTERNAL_POSE_GAIN`] per external pose (the
//! flight response the rest of the model is tuned with); the variances follow the filter's
//! scalar update per axis: a measurement of variance [`MEASUREMENT_VARIANCE_M2`]
//! (`locSrv.extPosStdDev` = 0.01 m) shrinks P to P·R/(P + R), and between measurements P
//! grows by [`PROCESS_NOISE_M2_PER_S`]. After `kalman.resetEstimation` the estimate is back
//! at the origin (the firmware's `kalman.initialX/Y/Z`) with the firmware's initial
//! uncertainty; poses at 100 Hz settle P near 3·10⁻⁵ m² within a few frames, and without
//! poses it climbs past 10⁻³ m² in about a second.

use nalgebra::Vector3;

/// Position variances right after a reset, m²: the firmware's initial standard deviations
/// (100 m horizontally, 1 m vertically) squared.
pub const INITIAL_VARIANCE_M2: [f64; 3] = [1e4, 1e4, 1.0];
/// Variance of one external position, m² (`locSrv.extPosStdDev` 0.01 m, squared).
pub const MEASUREMENT_VARIANCE_M2: f64 = 1e-4;
/// Growth of each position variance without measurements, m²/s.
pub const PROCESS_NOISE_M2_PER_S: f64 = 1e-3;
/// The variances never grow past this, m² (the firmware resets a diverged filter).
const MAX_VARIANCE_M2: f64 = 1e4;

/// A fault of the estimator that the pre-flight gate must catch (`rpf sim` injects them).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum EstimatorFault {
    /// A healthy filter.
    #[default]
    None,
    /// The external poses never reach the filter (wrong radio channel, a broadcast the drone
    /// does not hear): the variances never settle and the estimate stays where the reset
    /// put it.
    NoPoses,
    /// The filter converges, but on a position this far from the one Motive streams (a
    /// swapped rigid body, another frame's origin), m.
    Bias(Vector3<f64>),
}

/// Estimate − truth and the variances.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimator {
    offset: Vector3<f64>,
    variance_m2: [f64; 3],
    fault: EstimatorFault,
}

impl Estimator {
    /// A filter that booted on the truth, settled (the firmware resets it at boot on the
    /// origin, but a station always resets it again before flying).
    pub fn new(fault: EstimatorFault) -> Self {
        Estimator { offset: Vector3::zeros(), variance_m2: [MEASUREMENT_VARIANCE_M2; 3], fault }
    }

    /// `kalman.resetEstimation`: back to the origin, with the initial uncertainty.
    pub fn reset(&mut self, truth: Vector3<f64>) {
        self.offset = -truth;
        self.variance_m2 = INITIAL_VARIANCE_M2;
    }

    /// An external position measured at `measured` while the body is at `truth`.
    pub fn measure(&mut self, truth: Vector3<f64>, measured: Vector3<f64>) {
        let measured = match self.fault {
            EstimatorFault::None => measured,
            EstimatorFault::NoPoses => return,
            EstimatorFault::Bias(b) => measured + b,
        };
        let estimate = truth + self.offset;
        self.offset += (measured - estimate) * super::EXTERNAL_POSE_GAIN;
        for p in &mut self.variance_m2 {
            *p = *p * MEASUREMENT_VARIANCE_M2 / (*p + MEASUREMENT_VARIANCE_M2);
        }
    }

    /// Time passes without a measurement.
    pub fn predict(&mut self, dt_s: f64) {
        for p in &mut self.variance_m2 {
            *p = (*p + PROCESS_NOISE_M2_PER_S * dt_s).min(MAX_VARIANCE_M2);
        }
    }

    /// Estimate − truth, m.
    pub fn offset(&self) -> Vector3<f64> {
        self.offset
    }

    /// `kalman.varPX/varPY/varPZ`, m².
    pub fn variance_m2(&self) -> [f64; 3] {
        self.variance_m2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(e: &mut Estimator, truth: Vector3<f64>, seconds: f64) {
        for _ in 0..(seconds * 100.0) as usize {
            e.predict(0.01);
            e.measure(truth, truth);
        }
    }

    #[test]
    fn poses_settle_the_variances_and_pull_the_estimate_onto_the_truth() {
        let truth = Vector3::new(1.0, -2.0, 0.0);
        let mut e = Estimator::new(EstimatorFault::None);
        e.reset(truth);
        assert_eq!(e.variance_m2(), INITIAL_VARIANCE_M2);
        assert!((e.offset() + truth).norm() < 1e-12, "the reset puts the estimate on the origin");
        run(&mut e, truth, 0.5);
        assert!(e.variance_m2().iter().all(|p| *p < 1e-4), "{:?}", e.variance_m2());
        assert!(e.offset().norm() < 1e-6);
        // Without poses the variances climb past the gate's 10⁻³ m² within about a second.
        for _ in 0..150 {
            e.predict(0.01);
        }
        assert!(e.variance_m2().iter().all(|p| *p > 1e-3), "{:?}", e.variance_m2());
    }

    #[test]
    fn the_faults_leave_the_variances_high_or_the_estimate_off() {
        let truth = Vector3::new(1.0, 2.0, 0.0);
        let mut e = Estimator::new(EstimatorFault::NoPoses);
        e.reset(truth);
        run(&mut e, truth, 2.0);
        assert!(e.variance_m2().iter().all(|p| *p >= 1.0), "{:?}", e.variance_m2());
        let bias = Vector3::new(0.5, 0.0, 0.0);
        let mut e = Estimator::new(EstimatorFault::Bias(bias));
        e.reset(truth);
        run(&mut e, truth, 1.0);
        assert!(e.variance_m2().iter().all(|p| *p < 1e-4));
        assert!((e.offset() - bias).norm() < 1e-6, "{:?}", e.offset());
    }
}
