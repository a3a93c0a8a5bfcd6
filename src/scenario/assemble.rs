//! The whole file: every section checked, then the cross-section checks (the sampled
//! loop's stability, the delay line's size), assembled into a [`Scenario`].

use std::path::Path;

use rt_core::{DelayModel, JointState, MasterSample, Vector};

use super::check::{Labels, check, check_vector};
use super::schema::{DelayFile, DelayModelKind, InitialFile, ScenarioFile, TrajectoryFile};
use super::{
    ArmDynamics, ArmPair, ControllerSettings, DelayMode, DelaySettings, MAX_DELAY_LINE_SAMPLES,
    Overrides, RunSettings, Scenario, ScenarioError, defaults, ranges,
};

/// What checking a file needs besides the file and its arm.
pub(super) struct Context<'a> {
    /// The name when the file has no `name`.
    pub(super) default_name: String,
    /// Where relative files are looked up.
    pub(super) base_dir: Option<&'a Path>,
    /// The fields set from the command line.
    pub(super) labels: &'a Labels,
    /// The command line's overrides.
    pub(super) overrides: &'a Overrides,
}

impl ScenarioFile {
    /// Checks every section for the `N`-joint `arm` (already resolved from `[arm]`: its
    /// nominal and true models).
    pub(super) fn check<const N: usize, D: ArmDynamics<N>>(
        &self,
        ctx: &Context<'_>,
        arm: ArmPair<D>,
    ) -> Result<Scenario<N, D>, ScenarioError> {
        let labels = ctx.labels;
        let mut warnings = Vec::new();
        let run = self.run.check(labels, &mut warnings)?;
        let (initial, q_m) = self.initial.check::<N>(labels)?;
        let controller = self
            .controller
            .check(labels, &arm.nominal.inertia(&initial.q))?;
        warn_unstable_lambda(&run, &controller, &mut warnings);
        let (delay, mut delay_label) = self.delay.check(labels)?;
        let delay_mode = match self.delay {
            DelayFile::Network {} => DelayMode::Network,
            _ => DelayMode::Emulated,
        };
        let delay_model = match self.delay.model() {
            DelayModelKind::Paper => DelayModel::Paper,
            DelayModelKind::Arrival => {
                delay_label.push_str(",arrival");
                DelayModel::Arrival
            }
        };
        let delay_change_settle_s = self
            .metrics
            .delay_change_settle_s
            .map(|v| {
                check(
                    labels,
                    "metrics.delay_change_settle_s",
                    v,
                    ranges::DELAY_CHANGE_SETTLE_S,
                )
            })
            .transpose()?;
        let paper = TrajectoryFile::paper(N);
        let trajectory = self.master.trajectory.as_ref().unwrap_or(&paper);
        let master = trajectory.check(labels, q_m, ctx.base_dir)?;
        let master_rest =
            MasterSample::at_rest(plant_sim::MasterTrajectory::sample(&master, 0.0).q);
        let safety = self.safety.check(labels, run.rate_hz, ctx.overrides)?;
        check_delay_line(
            labels,
            &run,
            delay.max_delay_ns(),
            safety.master_lookahead_periods(),
        )?;
        Ok(Scenario {
            name: self
                .name
                .clone()
                .unwrap_or_else(|| ctx.default_name.clone()),
            description: self.description.clone().unwrap_or_default(),
            run,
            controller,
            delay: DelaySettings {
                profile: delay,
                label: delay_label,
                model: delay_model,
                mode: delay_mode,
            },
            delay_change_settle_s,
            master,
            master_rest,
            initial,
            arm,
            disturbance: super::disturbance::check_all(labels, &self.disturbance)?,
            limits: self.limits.check(labels)?,
            safety,
            faults: self.faults.as_ref().map(|f| f.check(labels)).transpose()?,
            warnings,
        })
    }
}

/// `Lambda h >= 2` is allowed but makes the sampled loop unstable: warn.
fn warn_unstable_lambda<const N: usize>(
    run: &RunSettings,
    controller: &ControllerSettings<N>,
    warnings: &mut Vec<String>,
) {
    let h = run.period_ns as f64 / 1e9;
    for (i, l) in controller.gains.lambda.iter().enumerate() {
        if l * h >= 2.0 {
            warnings.push(format!(
                "controller.lambda[{i}] * h = {l} * {h} s = {:.3} >= 2: the sampled loop is unstable (raise run.rate_hz above {:.0} Hz)",
                l * h,
                l / 2.0
            ));
        }
    }
}

/// The delay line the largest delay needs at this rate must fit.
fn check_delay_line(
    labels: &Labels,
    run: &RunSettings,
    max_delay_ns: i64,
    lookahead_periods: u32,
) -> Result<(), ScenarioError> {
    let required =
        rt_core::pipeline::required_line_capacity(max_delay_ns, run.period_ns, lookahead_periods);
    if required > MAX_DELAY_LINE_SAMPLES {
        return Err(ScenarioError::Invalid {
            field: labels.name("delay"),
            reason: format!(
                "a maximum delay of {} s at {} Hz needs a delay line of {required} samples: allowed is at most {MAX_DELAY_LINE_SAMPLES} (lower the delay or the rate)",
                max_delay_ns as f64 / 1e9,
                run.rate_hz
            ),
        });
    }
    Ok(())
}

impl InitialFile {
    /// The slave's initial state, and the master's rest position if the file gives one.
    fn check<const N: usize>(
        &self,
        labels: &Labels,
    ) -> Result<(JointState<N>, Option<Vector<N>>), ScenarioError> {
        let zero = Vector::repeat(defaults::INITIAL);
        let q = match &self.q_s_rad {
            Some(v) => check_vector(labels, "initial.q_s_rad", v, ranges::INITIAL_Q)?,
            None => zero,
        };
        let qd = match &self.qd_s_rad_s {
            Some(v) => check_vector(labels, "initial.qd_s_rad_s", v, ranges::INITIAL_QD)?,
            None => zero,
        };
        let q_m = self
            .q_m_rad
            .as_ref()
            .map(|v| check_vector(labels, "initial.q_m_rad", v, ranges::INITIAL_Q))
            .transpose()?;
        Ok((JointState { q, qd }, q_m))
    }
}
