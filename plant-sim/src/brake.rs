//! The plant's holding brake: what the arm does when the torque command goes stale.
//!
//! A real arm's drives watch their command stream; when it stops (the controller died or
//! stalled) they disable the motor torque and drop the spring-applied joint brakes. This
//! module is that behaviour as a pure state machine plus a brake torque and a locked-joint
//! constraint for the plant's integrator. It knows ticks, not clocks: the plant calls
//! [`Brake::on_tick`] once per period with what arrived.
//!
//! The brake model, per joint `i`, while engaged:
//! - **slipping** (`|q'_i| >= lock_below_radps`, or the lock could not hold): the motor
//!   torque is off and the brake applies `tau_i = -B_i q'_i - F_i sat(q'_i / v_lock)`:
//!   viscous damping `B` plus a friction torque `F` (saturated near zero speed so the
//!   integrator does not chatter).
//! - **locked** (it slowed below `lock_below_radps`): the joint is held, `q'_i = q''_i = 0`,
//!   as long as the torque needed to hold it (gravity, coupling, disturbance) stays within
//!   `holding_torque_nm[i]`; beyond that it slips again.
//!
//! With `F = 0` and an unlimited holding torque this is the simple "damping to rest, then
//! hold" model: `tau = -B q'` until slow, then locked. Note that viscous damping alone
//! does not stop a joint that gravity drives downhill: it settles at the speed `G / B`,
//! and if that is above `lock_below_radps` the joint only locks if its speed happens to
//! pass through the lock band (e.g. while reversing). A friction torque `F` larger than
//! the gravity load is what stops it, as in a real brake.
//!
//! Integration: evaluate [`Brake::joint_torque`] and [`Brake::acceleration`] inside each
//! RK4 stage (the brake torque depends on `q'`), and call [`Brake::update_locks`] after
//! each sub-step. Inside the lock band the friction acts like a damping of `F / v_lock`,
//! which is stiff: keep `h F / v_lock` times the largest entry of `M^-1` below about 2
//! for an RK4 sub-step `h` (the tests use `h` = 0.25 ms, `F` = 200 N m, `v_lock` = 0.01).
//!
//! Life cycle: the brake starts **engaged** (power-on: an arm holds itself until its
//! controller is live) and releases on the first torque command. After
//! `brake_after_periods` periods without a fresh command, or on an explicit brake
//! request, it engages and reports the tick. It then stays engaged until [`Brake::reset`]
//! ([`BrakeRelease::Latch`], the safe default) or releases on the next fresh command
//! ([`BrakeRelease::OnFreshTorque`]).
//!
//! ```
//! use plant_sim::brake::{Brake, BrakeConfig, BrakeEvent, CommandArrival, BrakeCause};
//! use rt_core::Vector;
//! let mut brake = Brake::new(BrakeConfig::<2>::viscous(3, Vector::<2>::new(50.0, 10.0)))
//!     .expect("valid config");
//! assert!(brake.is_engaged()); // power-on
//! assert_eq!(brake.on_tick(0, CommandArrival::Torque), Some(BrakeEvent::Released { tick: 0 }));
//! assert_eq!(brake.on_tick(1, CommandArrival::Nothing), None);
//! assert_eq!(brake.on_tick(2, CommandArrival::Nothing), None);
//! assert_eq!(
//!     brake.on_tick(3, CommandArrival::Nothing),
//!     Some(BrakeEvent::Engaged { tick: 3, cause: BrakeCause::StaleCommand { missed_periods: 3 } })
//! );
//! // The motor torque is gone; the brake opposes the motion.
//! let tau = brake.joint_torque(&Vector::<2>::new(100.0, 100.0), &Vector::<2>::new(1.0, -1.0));
//! assert_eq!(tau, Vector::<2>::new(-50.0, 10.0));
//! ```

use rt_core::safety::SafetyConfigError;
use rt_core::{Dynamics, Vector};

/// What the brake does once engaged by a fault.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrakeRelease {
    /// Stay engaged until [`Brake::reset`]: a fault needs an operator to re-arm. The default.
    Latch,
    /// Release as soon as a fresh torque command arrives (for tests of transient stalls).
    OnFreshTorque,
}

/// Brake parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrakeConfig<const N: usize> {
    /// Engage after this many consecutive periods without a fresh torque command (>= 1).
    /// The last command is therefore applied (zero-order hold) for at most this many
    /// periods in total.
    pub brake_after_periods: u32,
    /// Viscous damping `B` per joint, N m s / rad (finite, > 0).
    pub damping_nm_s_per_rad: Vector<N>,
    /// Friction torque `F` per joint while slipping, N m (finite, >= 0).
    pub friction_nm: Vector<N>,
    /// A slipping joint slower than this locks, rad/s (finite, >= 0; 0 = never lock).
    /// Also the speed scale of the friction's saturation.
    pub lock_below_radps: f64,
    /// Largest torque a locked joint holds before it slips, N m (> 0; `+inf` = ideal lock).
    pub holding_torque_nm: Vector<N>,
    /// What releases a fault-engaged brake.
    pub release: BrakeRelease,
}

impl<const N: usize> BrakeConfig<N> {
    /// Damping `B`, no friction, an ideal lock below 0.01 rad/s, latched: the "damping to
    /// rest, then hold" model.
    pub fn viscous(brake_after_periods: u32, damping_nm_s_per_rad: Vector<N>) -> Self {
        Self {
            brake_after_periods,
            damping_nm_s_per_rad,
            friction_nm: Vector::zeros(),
            lock_below_radps: 0.01,
            holding_torque_nm: Vector::repeat(f64::INFINITY),
            release: BrakeRelease::Latch,
        }
    }

    /// Checks every field's range; the error names the field, joint and value.
    ///
    /// ```
    /// use plant_sim::brake::BrakeConfig;
    /// use rt_core::Vector;
    /// let err = BrakeConfig::<2>::viscous(0, Vector::<2>::new(1.0, 1.0)).validate().unwrap_err();
    /// assert_eq!(err.parameter, "brake_after_periods");
    /// ```
    pub fn validate(&self) -> Result<(), SafetyConfigError> {
        SafetyConfigError::require_periods("brake_after_periods", self.brake_after_periods)?;
        for i in 0..N {
            let b = self.damping_nm_s_per_rad[i];
            if !(b.is_finite() && b > 0.0) {
                return Err(SafetyConfigError::joint(
                    "damping_nm_s_per_rad",
                    i,
                    b,
                    "finite and > 0 N m s/rad",
                ));
            }
            let f = self.friction_nm[i];
            if !(f.is_finite() && f >= 0.0) {
                return Err(SafetyConfigError::joint(
                    "friction_nm",
                    i,
                    f,
                    "finite and >= 0 N m",
                ));
            }
            let h = self.holding_torque_nm[i];
            if h.is_nan() || h <= 0.0 {
                return Err(SafetyConfigError::joint(
                    "holding_torque_nm",
                    i,
                    h,
                    "> 0 N m (+inf = ideal lock)",
                ));
            }
        }
        let v = self.lock_below_radps;
        if !(v.is_finite() && v >= 0.0) {
            return Err(SafetyConfigError::new(
                "lock_below_radps",
                v,
                "finite and >= 0 rad/s",
            ));
        }
        Ok(())
    }
}

/// What reached the plant from the controller in one period.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CommandArrival {
    /// No new torque command.
    Nothing,
    /// A fresh, valid torque command.
    Torque,
    /// A command that asks for the brake (the controller stopped commanding, e.g. it lost
    /// the plant state). Engages immediately, and latches like a stale-command fault, also
    /// when it arrives during the power-on hold.
    BrakeRequest,
}

/// Why the brake is engaged.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrakeCause {
    /// Power-on (or after [`Brake::reset`]): no torque command has arrived yet.
    PowerOn,
    /// No fresh torque command for `missed_periods` periods.
    StaleCommand {
        /// Consecutive periods without a command when it engaged.
        missed_periods: u32,
    },
    /// The controller asked for it ([`CommandArrival::BrakeRequest`]).
    Requested,
}

/// A change of the brake's state, with the tick it happened at.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrakeEvent {
    /// The motor torque was cut and the brake applied.
    Engaged {
        /// Plant tick.
        tick: u64,
        /// Why.
        cause: BrakeCause,
    },
    /// The brake released; commanded torque is applied again.
    Released {
        /// Plant tick.
        tick: u64,
    },
}

/// Whether the drive applies the commanded torque or the brake holds the arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BrakeState {
    /// Commanded torque is applied.
    Released,
    /// The brake acts; commanded torque is ignored.
    Engaged {
        /// Tick it engaged at (`None` for power-on).
        since_tick: Option<u64>,
        /// Why.
        cause: BrakeCause,
    },
}

/// The brake watchdog and model for an `N`-joint arm.
#[derive(Clone, Copy, Debug)]
pub struct Brake<const N: usize> {
    config: BrakeConfig<N>,
    state: BrakeState,
    last_command_tick: Option<u64>,
    locked: [bool; N],
}

impl<const N: usize> Brake<N> {
    /// A brake engaged for power-on, released by the first torque command.
    pub fn new(config: BrakeConfig<N>) -> Result<Self, SafetyConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            state: BrakeState::Engaged {
                since_tick: None,
                cause: BrakeCause::PowerOn,
            },
            last_command_tick: None,
            locked: [false; N],
        })
    }

    /// Back to power-on: engaged until the next torque command (the operator's re-arm
    /// after a latched fault). Locks are kept: the arm is still held.
    pub fn reset(&mut self) {
        self.state = BrakeState::Engaged {
            since_tick: None,
            cause: BrakeCause::PowerOn,
        };
        self.last_command_tick = None;
    }

    /// One plant period: what arrived from the controller at `tick`. Returns the state
    /// change, if any. Call it once per tick, before applying [`joint_torque`](Self::joint_torque).
    pub fn on_tick(&mut self, tick: u64, arrival: CommandArrival) -> Option<BrakeEvent> {
        match arrival {
            CommandArrival::Torque => {
                self.last_command_tick = Some(tick);
                let releases = match self.state {
                    BrakeState::Released => false,
                    BrakeState::Engaged {
                        cause: BrakeCause::PowerOn,
                        ..
                    } => true,
                    BrakeState::Engaged { .. } => {
                        self.config.release == BrakeRelease::OnFreshTorque
                    }
                };
                if releases {
                    self.state = BrakeState::Released;
                    self.locked = [false; N];
                    Some(BrakeEvent::Released { tick })
                } else {
                    None
                }
            }
            CommandArrival::BrakeRequest => {
                self.last_command_tick = Some(tick);
                if let BrakeState::Engaged {
                    cause: BrakeCause::PowerOn,
                    ..
                } = self.state
                {
                    // A request is a fault: it turns the releasable power-on hold into a
                    // latched engagement.
                    self.state = BrakeState::Released;
                }
                self.engage(tick, BrakeCause::Requested)
            }
            CommandArrival::Nothing => {
                let last = self.last_command_tick?;
                let missed = tick.saturating_sub(last);
                let missed_periods = u32::try_from(missed).unwrap_or(u32::MAX);
                if missed_periods >= self.config.brake_after_periods {
                    self.engage(tick, BrakeCause::StaleCommand { missed_periods })
                } else {
                    None
                }
            }
        }
    }

    fn engage(&mut self, tick: u64, cause: BrakeCause) -> Option<BrakeEvent> {
        if self.is_engaged() {
            return None;
        }
        self.state = BrakeState::Engaged {
            since_tick: Some(tick),
            cause,
        };
        Some(BrakeEvent::Engaged { tick, cause })
    }

    /// Whether the brake acts (the commanded torque is ignored).
    pub fn is_engaged(&self) -> bool {
        matches!(self.state, BrakeState::Engaged { .. })
    }

    /// The current state.
    pub fn state(&self) -> BrakeState {
        self.state
    }

    /// Which joints are locked.
    pub fn locked(&self) -> &[bool; N] {
        &self.locked
    }

    /// The joint torque the drive and brake apply, N m: `commanded` when released; when
    /// engaged, the brake's `-B q' - F sat(q' / v_lock)` on slipping joints and 0 on locked
    /// ones (their holding torque is the constraint of [`acceleration`](Self::acceleration)).
    pub fn joint_torque(&self, commanded: &Vector<N>, qd: &Vector<N>) -> Vector<N> {
        if !self.is_engaged() {
            return *commanded;
        }
        let v_lock = self.config.lock_below_radps;
        Vector::from_fn(|i, _| {
            if self.locked[i] {
                return 0.0;
            }
            let v = qd[i];
            let friction_dir = if v_lock > 0.0 {
                (v / v_lock).clamp(-1.0, 1.0)
            } else {
                signum0(v)
            };
            -self.config.damping_nm_s_per_rad[i] * v - self.config.friction_nm[i] * friction_dir
        })
    }

    /// Forward dynamics with the locked joints held: `q''_i = 0` on locked joints, and the
    /// free joints follow `M_FF q''_F = (f - C q' - G)_F` (with `f = tau + d` and `q'_i = 0`
    /// on locked joints). `None` when the model's inertia is not positive definite.
    pub fn acceleration<D: Dynamics<N>>(
        &self,
        model: &D,
        q: &Vector<N>,
        qd: &Vector<N>,
        generalized_force: &Vector<N>,
    ) -> Option<Vector<N>> {
        if !self.locked.iter().any(|&l| l) {
            return model.acceleration(q, qd, generalized_force);
        }
        let mut m = model.inertia(q);
        let mut rhs = generalized_force - model.coriolis(q, qd) * qd - model.gravity(q);
        for i in 0..N {
            if self.locked[i] {
                for j in 0..N {
                    m[(i, j)] = 0.0;
                    m[(j, i)] = 0.0;
                }
                m[(i, i)] = 1.0;
                rhs[i] = 0.0;
            }
        }
        m.cholesky().map(|chol| chol.solve(&rhs))
    }

    /// The torque each locked joint's brake must supply to hold it, N m (0 on free joints):
    /// `lambda_L = (M q'' + C q' + G - f)_L` with the constrained `q''`.
    fn holding_torque<D: Dynamics<N>>(
        &self,
        model: &D,
        q: &Vector<N>,
        qd: &Vector<N>,
        generalized_force: &Vector<N>,
    ) -> Option<Vector<N>> {
        let qdd = self.acceleration(model, q, qd, generalized_force)?;
        let need = model.inertia(q) * qdd + model.coriolis(q, qd) * qd + model.gravity(q)
            - generalized_force;
        Some(Vector::from_fn(
            |i, _| if self.locked[i] { need[i] } else { 0.0 },
        ))
    }

    /// Between integration steps: locks the slipping joints slower than
    /// `lock_below_radps` (setting their `q'` to 0) and unlocks the locked ones whose
    /// holding torque would exceed `holding_torque_nm`. Does nothing when released.
    /// `generalized_force` is `tau + d` with `tau` from [`joint_torque`](Self::joint_torque).
    /// Returns how many joints are locked afterwards.
    ///
    /// ```
    /// use plant_sim::brake::{Brake, BrakeConfig};
    /// use rt_core::{TwoLinkArm, Vector};
    /// let arm = TwoLinkArm::PAPER;
    /// let mut brake = Brake::new(BrakeConfig::<2>::viscous(1, Vector::<2>::new(50.0, 10.0)))
    ///     .expect("valid config"); // engaged at power-on
    /// let q = Vector::<2>::new(0.3, 0.2);
    /// let mut qd = Vector::<2>::new(0.005, 0.5);
    /// assert_eq!(brake.update_locks(&arm, &q, &mut qd, &Vector::<2>::zeros()), 1);
    /// assert_eq!(qd[0], 0.0);
    /// // The locked joint does not accelerate, whatever gravity does.
    /// let qdd = brake.acceleration(&arm, &q, &qd, &Vector::<2>::zeros()).expect("M > 0");
    /// assert_eq!(qdd[0], 0.0);
    /// ```
    pub fn update_locks<D: Dynamics<N>>(
        &mut self,
        model: &D,
        q: &Vector<N>,
        qd: &mut Vector<N>,
        generalized_force: &Vector<N>,
    ) -> usize {
        if !self.is_engaged() {
            return 0;
        }
        let before = *qd;
        for i in 0..N {
            if !self.locked[i] && qd[i].abs() < self.config.lock_below_radps {
                self.locked[i] = true;
                qd[i] = 0.0;
            }
        }
        if let Some(need) = self.holding_torque(model, q, qd, generalized_force) {
            for i in 0..N {
                // A NaN `need` (non-finite inputs) keeps the lock: the safe side.
                if self.locked[i] && need[i].abs() > self.config.holding_torque_nm[i] {
                    // Slips: a joint that was only about to lock keeps its speed.
                    self.locked[i] = false;
                    qd[i] = before[i];
                }
            }
        }
        self.locked.iter().filter(|&&l| l).count()
    }
}

fn signum0(v: f64) -> f64 {
    if v > 0.0 {
        1.0
    } else if v < 0.0 {
        -1.0
    } else {
        0.0
    }
}
