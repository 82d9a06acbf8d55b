//! State estimation: COM position and velocity from simulated IMU and joint-encoder readings.
//!
//! Sensors (simulated from the plant's true state, deterministic seeded noise):
//! - IMU: horizontal COM acceleration, the true mean acceleration over the last tick plus white
//!   Gaussian noise of `accel_noise` m/s^2 (the pelvis is taken at the COM).
//! - Encoders: the stance leg's joint angles plus white Gaussian noise of `encoder_noise` rad;
//!   forward kinematics from the stance ankle then measures the COM position.
//!
//! Filter: per horizontal axis a two-state Kalman filter `[x, xd]`, the IMU acceleration as the
//! known input (`x += xd dt + a dt^2/2`, `xd += a dt`, process noise from `accel_noise`), the
//! kinematic position as the measurement (noise `position_noise` m). Noise comes from a
//! xorshift64* generator with Box-Muller, so a run is reproducible bit for bit from its seed.

/// xorshift64* pseudo-random generator (Vigna 2016), 64-bit state, never zero.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct XorShift64 {
    /// Generator state.
    pub state: u64,
}

impl XorShift64 {
    /// From a seed (0 is replaced by a fixed non-zero constant).
    pub fn new(seed: u64) -> Self {
        Self {
            state: if seed == 0 {
                0x9E37_79B9_7F4A_7C15
            } else {
                seed
            },
        }
    }

    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        let mut x = self.state;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.state = x;
        x.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }

    /// Uniform in `(0, 1]`.
    pub fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) as f64 + 1.0) / (1u64 << 53) as f64
    }

    /// Standard normal (Box-Muller; one of the pair, so the state stays a single u64).
    pub fn gaussian(&mut self) -> f64 {
        let (u1, u2) = (self.uniform(), self.uniform());
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}

/// Noise levels and filter tuning.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorConfig {
    /// IMU acceleration noise (standard deviation), m/s^2.
    pub accel_noise: f64,
    /// Encoder angle noise (standard deviation), rad.
    pub encoder_noise: f64,
    /// Kinematic position measurement noise assumed by the filter, m.
    pub position_noise: f64,
}

/// Two-state Kalman filter of one axis.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AxisFilter {
    /// Estimated position, m.
    pub x: f64,
    /// Estimated velocity, m/s.
    pub xd: f64,
    /// Covariance `[[p00, p01], [p01, p11]]` (m^2, m^2/s, m^2/s^2).
    pub p: [f64; 3],
}

impl AxisFilter {
    /// Starting at a known position and velocity, with a small initial uncertainty.
    pub fn new(x: f64, xd: f64, c: &EstimatorConfig) -> Self {
        let s = c.position_noise.max(1e-6);
        Self {
            x,
            xd,
            p: [s * s, 0.0, 1e-4],
        }
    }

    /// Predicts over `dt` s with the measured acceleration `a` (m/s^2), then corrects with the
    /// measured position `z` (m).
    pub fn update(&mut self, dt: f64, a: f64, z: f64, c: &EstimatorConfig) {
        self.x += self.xd * dt + 0.5 * a * dt * dt;
        self.xd += a * dt;
        let [p00, p01, p11] = self.p;
        let q = c.accel_noise * c.accel_noise;
        // P = F P F^T + G G^T q with F = [[1, dt], [0, 1]], G = [dt^2/2, dt].
        let n00 = p00 + 2.0 * dt * p01 + dt * dt * p11 + 0.25 * dt.powi(4) * q;
        let n01 = p01 + dt * p11 + 0.5 * dt.powi(3) * q;
        let n11 = p11 + dt * dt * q;
        let rr = (c.position_noise * c.position_noise).max(1e-18);
        let s = n00 + rr;
        let (k0, k1) = (n00 / s, n01 / s);
        let innovation = z - self.x;
        self.x += k0 * innovation;
        self.xd += k1 * innovation;
        self.p = [(1.0 - k0) * n00, (1.0 - k0) * n01, n11 - k1 * n01];
    }
}

/// The estimator: noise generator and one filter per horizontal axis (x, y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimator {
    /// Configuration.
    pub config: EstimatorConfig,
    /// Noise generator.
    pub rng: XorShift64,
    /// Filters for x and y.
    pub axes: [AxisFilter; 2],
    /// True velocity at the previous update (for the IMU's mean acceleration), m/s.
    pub last_velocity: [f64; 2],
}

impl Estimator {
    /// Starts at the true COM `pos` (m) and `vel` (m/s).
    pub fn new(config: EstimatorConfig, seed: u64, pos: [f64; 2], vel: [f64; 2]) -> Self {
        let axes = [
            AxisFilter::new(pos[0], vel[0], &config),
            AxisFilter::new(pos[1], vel[1], &config),
        ];
        Self {
            config,
            rng: XorShift64::new(seed),
            axes,
            last_velocity: vel,
        }
    }

    /// A noisy IMU reading of the true mean acceleration over the last `dt` s.
    pub fn imu(&mut self, vel: [f64; 2], dt: f64) -> [f64; 2] {
        let mut a = [0.0; 2];
        for (i, ai) in a.iter_mut().enumerate() {
            let true_a = if dt > 0.0 {
                (vel[i] - self.last_velocity[i]) / dt
            } else {
                0.0
            };
            *ai = true_a + self.config.accel_noise * self.rng.gaussian();
        }
        self.last_velocity = vel;
        a
    }

    /// Adds encoder noise to a joint angle, rad.
    pub fn encoder(&mut self, angle: f64) -> f64 {
        angle + self.config.encoder_noise * self.rng.gaussian()
    }

    /// Runs both filters over `dt` s with IMU accelerations `accel` and kinematic positions `pos`.
    pub fn update(&mut self, dt: f64, accel: [f64; 2], pos: [f64; 2]) {
        let c = self.config;
        for i in 0..2 {
            self.axes[i].update(dt, accel[i], pos[i], &c);
        }
    }

    /// Estimated `(position, velocity)` per axis.
    pub fn estimate(&self) -> ([f64; 2], [f64; 2]) {
        (
            [self.axes[0].x, self.axes[1].x],
            [self.axes[0].xd, self.axes[1].xd],
        )
    }
}
