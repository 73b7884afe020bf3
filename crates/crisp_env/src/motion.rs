//! How an end-effector action moves a gripper: exactly, or Fetch-like with lag.
//!
//! The authors' tasks drive a Fetch arm through a `MuJoCo` mocap body: every step the mocap
//! target is put back on the gripper and moved by `0.05 * a`, and the arm follows it through a
//! soft weld, so the gripper realizes only part of the offset in one step and keeps moving for
//! a few steps after each command. [`Tracking`] models that response as a damped spring on each
//! axis: the grip point `x` with velocity `v` is pulled toward the target `r = x_0 + 0.05 a`
//! (`x_0` where the step began) by `x'' = w^2 (r - x) - 2 zeta w x'`, `w = 1 / time_constant`.
//!
//! **The fit** (docs/results/fidelity.md, `scripts/fit_tracking.py`): on the authors' published pick
//! demo, 17 consecutive steps of (|clipped action xyz|, gripper displacement) starting from rest,
//! a grid search over the time constant (0.01-0.04 s) and damping ratio (0.5-1.5) with the
//! 20 substeps of 0.002 s gives `time_constant = 0.0225 s`, `damping_ratio = 0.9`, with a
//! largest error of 1.3 mm per step (displacements 5-49 mm). The response at full action on one
//! axis from rest: 28, 34, 33, 33 mm per step; after the action drops to 0 the gripper coasts
//! 4 mm more.
//!
//! The spring's state at a step boundary is the grip point and its velocity, so an
//! observation that holds both (the tasks' do) is a complete state: `reset_to_state` then
//! reproduces a trajectory step for step.

/// How an action moves the grip point.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Motion {
    /// Exactly `action_scale * a` per step, whatever came before (the `-easy` tasks).
    Exact,
    /// The target is `action_scale * a` from where the step begins; the grip point follows it
    /// through a damped spring ([`Tracking`]).
    Tracking(Tracking),
}

impl Motion {
    /// One substep of `dt` seconds of the tracking spring; `None` under exact motion. What every
    /// gripper task keeps to step with.
    pub fn transition(&self, dt: f32) -> Option<Transition> {
        match self {
            Motion::Exact => None,
            Motion::Tracking(t) => Some(t.transition(dt)),
        }
    }
}

/// The shortest move rapier's kinematic character controller makes in one substep (metres): it
/// drops a desired translation shorter than this (`move_shape`'s 1e-5).
pub const CONTROLLER_THRESHOLD: f32 = 1.0e-5;

/// The damped spring of [`Motion::Tracking`]. Defaults: the fit to the authors' pick demo (see
/// the module docs).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Tracking {
    /// `1 / w` in seconds (0.0225, fitted).
    pub time_constant: f32,
    /// `zeta`: 1 is critical damping (0.9, fitted).
    pub damping_ratio: f32,
    /// Whether a substep's move that the character controller drops for being under
    /// [`CONTROLLER_THRESHOLD`] leaves the axis its velocity (true), so that the spring builds
    /// up and the grip point creeps toward any target, as the authors' mocap arm does; or
    /// counts as a stop, like a wall (false, the default: the physics every task was built and
    /// benchmarked with). Without creep, on the tasks whose gripper moves through the
    /// controller (`maze`, and `bin`, `hollow` and `kitchen`, which have scenery to sweep
    /// against; not `pick`), an action under about 0.07 from rest never moves the gripper
    /// (0.05 moves it 0 mm, 0.1 moves it 2.8 mm; docs/results/fidelity.md, "A dead band").
    /// `maze-small` creeps.
    pub creep: bool,
}

impl Default for Tracking {
    fn default() -> Self {
        Self { time_constant: 0.0225, damping_ratio: 0.9, creep: false }
    }
}

impl Tracking {
    /// Whether both parameters are finite and positive (the spring is stable).
    pub fn is_valid(&self) -> bool {
        self.time_constant.is_finite() && self.time_constant > 0.0 && self.damping_ratio.is_finite() && self.damping_ratio > 0.0
    }

    /// The exact transition of `(x - r, v)` over `dt` seconds: the matrix exponential of
    /// `[[0, 1], [-w^2, -2 zeta w]] dt`, by scaling and squaring of its Taylor series (f64).
    pub fn transition(&self, dt: f32) -> Transition {
        let w = 1.0 / f64::from(self.time_constant);
        let a = [[0.0, 1.0], [-w * w, -2.0 * f64::from(self.damping_ratio) * w]];
        let h = f64::from(dt);
        // Scale until |A h / 2^k| is small, sum the series, square back.
        let norm = a.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs())) * h;
        let squarings = norm.log2().ceil().max(0.0) as u32 + 4;
        let s = h / f64::from(2u32.pow(squarings));
        let m = [[a[0][0] * s, a[0][1] * s], [a[1][0] * s, a[1][1] * s]];
        let mul = |p: [[f64; 2]; 2], q: [[f64; 2]; 2]| {
            [[p[0][0] * q[0][0] + p[0][1] * q[1][0], p[0][0] * q[0][1] + p[0][1] * q[1][1]], [p[1][0] * q[0][0] + p[1][1] * q[1][0], p[1][0] * q[0][1] + p[1][1] * q[1][1]]]
        };
        let mut sum = [[1.0, 0.0], [0.0, 1.0]];
        let mut term = sum;
        for k in 1..=12 {
            term = mul(term, m);
            let f = 1.0 / f64::from(k);
            term = [[term[0][0] * f, term[0][1] * f], [term[1][0] * f, term[1][1] * f]];
            sum = [[sum[0][0] + term[0][0], sum[0][1] + term[0][1]], [sum[1][0] + term[1][0], sum[1][1] + term[1][1]]];
        }
        for _ in 0..squarings {
            sum = mul(sum, sum);
        }
        Transition { matrix: sum, creep: self.creep }
    }
}

/// One substep of [`Tracking`]: `(x - r, v)` after = `matrix (x - r, v)` before.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// The spring's transition matrix over one substep.
    pub matrix: [[f64; 2]; 2],
    /// [`Tracking::creep`].
    pub creep: bool,
}

impl Transition {
    /// Whether an axis that was to move `wanted` this substep, and moved `moved`, was stopped
    /// (and so loses its velocity): it moved otherwise than asked, unless under creep the whole
    /// move (`wanted_length` long) was under [`CONTROLLER_THRESHOLD`] and dropped for that.
    pub fn stopped(&self, wanted: f32, moved: f32, wanted_length: f32) -> bool {
        (moved - wanted).abs() > 1e-7 && !(self.creep && wanted_length <= CONTROLLER_THRESHOLD)
    }

    /// The displacement and the new velocity of one axis at offset `x - r` = `error` moving at
    /// `velocity`.
    pub fn advance(&self, error: f32, velocity: f32) -> (f32, f32) {
        let [[a, b], [c, d]] = self.matrix;
        let (e, v) = (f64::from(error), f64::from(velocity));
        let next = a * e + b * v;
        ((next - e) as f32, (c * e + d * v) as f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps the spring along one axis through `actions` (scale 0.05, 20 substeps of 0.002 s)
    /// from rest; returns each step's displacement.
    fn displacements(tracking: Tracking, actions: &[f32]) -> Vec<f32> {
        let m = tracking.transition(0.002);
        let (mut x, mut v) = (0.0f32, 0.0f32);
        actions
            .iter()
            .map(|a| {
                let (start, r) = (x, x + 0.05 * a);
                for _ in 0..20 {
                    let (dx, nv) = m.advance(x - r, v);
                    x += dx;
                    v = nv;
                }
                x - start
            })
            .collect()
    }

    #[test]
    fn the_transition_matches_the_closed_form_of_the_underdamped_spring() {
        let t = Tracking::default();
        let (w, z, h) = (1.0 / f64::from(t.time_constant), f64::from(t.damping_ratio), f64::from(0.002f32));
        let wd = w * (1.0 - z * z).sqrt();
        let decay = (-z * w * h).exp();
        // x(t) from x(0) = 1, v(0) = 0.
        let x = decay * ((wd * h).cos() + z * w / wd * (wd * h).sin());
        let m = t.transition(0.002).matrix;
        assert!((m[0][0] - x).abs() < 1e-12, "{} vs {x}", m[0][0]);
        // x(t) from x(0) = 0, v(0) = 1.
        assert!((m[0][1] - decay * (wd * h).sin() / wd).abs() < 1e-12);
    }

    #[test]
    fn the_fit_reproduces_the_authors_pick_demo_within_two_millimetres() {
        // The authors' pick demo (docs/results/fidelity.md): |clipped action| and displacement (m).
        let approach =
            [(1.39, 0.039), (1.15, 0.040), (0.91, 0.031), (0.73, 0.025), (0.58, 0.020), (0.46, 0.016), (0.37, 0.012), (0.29, 0.010), (0.23, 0.008), (0.18, 0.006), (0.15, 0.005)];
        let carry = [(1.62, 0.047), (1.45, 0.049), (1.30, 0.043), (1.07, 0.036), (0.85, 0.029), (0.68, 0.023)];
        for segment in [&approach[..], &carry[..]] {
            let actions: Vec<f32> = segment.iter().map(|s| s.0).collect();
            for (got, (_, want)) in displacements(Tracking::default(), &actions).iter().zip(segment) {
                assert!((got - want).abs() < 0.002, "{got} vs {want}");
            }
        }
    }

    #[test]
    fn full_action_settles_near_33_mm_per_step_and_coasts_after_release() {
        let d = displacements(Tracking::default(), &[1.0, 1.0, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0]);
        assert!((0.027..0.030).contains(&d[0]), "{d:?}");
        assert!((0.032..0.034).contains(&d[4]), "{d:?}");
        let coast: f32 = d[5..].iter().sum();
        assert!((0.003..0.005).contains(&coast), "{d:?}");
        assert!(d[7].abs() < 0.001, "{d:?}");
    }

    #[test]
    fn invalid_springs_are_recognized() {
        assert!(Tracking::default().is_valid());
        assert!(!Tracking { time_constant: 0.0, ..Tracking::default() }.is_valid());
        assert!(!Tracking { damping_ratio: f32::NAN, ..Tracking::default() }.is_valid());
    }
}
