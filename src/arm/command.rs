//! `teleop arm`: an arm's model at one state, for a person checking a URDF or for another
//! tool: `M`, `C`, `C q'`, `G` and the inverse-dynamics torque `M q'' + C q' + G`.

use std::path::PathBuf;
use std::process::ExitCode;

use rt_core::{Dynamics, SerialChain, Vector};
use serde::{Deserialize, Serialize};

use super::{ArmModel, ArmSpec, load};

/// The most joints `teleop arm` handles (rt-core's models are const-generic in `N`; the
/// command instantiates `N = 1..=MAX_JOINTS`).
pub const MAX_JOINTS: usize = 8;

/// `teleop arm --help`'s description (set on the subcommand in `cli.rs`, where clap reads
/// it).
pub const LONG_ABOUT: &str = "Print an arm's rigid-body dynamics at one state.\n\n\
    Loads a built-in arm or a URDF file, takes the serial chain from --base-link to \
    --tip-link (fixed joints folded into their links), and prints, at the state \
    (--q, --qd, --qdd), the terms of M(q) q'' + C(q, q') q' + G(q) = tau:\n  \
    M       the inertia matrix (CRBA)\n  \
    C       the Coriolis matrix, the Christoffel-consistent one (M' - 2C skew-symmetric)\n  \
    C q'    the Coriolis and centrifugal torques\n  \
    G       the gravity torques\n  \
    tau_id  the inverse-dynamics torque (RNEA)\n\
    Units: rad, rad/s, rad/s^2 and N m for revolute joints; m, m/s, m/s^2 and N for \
    prismatic ones. Joint order: base to tip.\n\n\
    Errors in the model (malformed XML, a link without <inertial>, a negative mass, an \
    inertia that is not positive definite, floating/planar/mimic joints, no path from base \
    to tip) name the element and its line, and exit with status 2.";

/// Print an arm's dynamics at one state.
#[derive(Debug, Clone, clap::Args)]
#[command(
    after_help = "Built-in arms: paper-2link (the paper's 2-link arm), puma560 (PUMA 560).\n\n\
    Examples:\n  \
    teleop arm --arm puma560 --q 0,0.5,-0.3,0,0.2,0 --qd 0.1,0,0,0,0,0 --qdd 0,0,0,0,0,0\n  \
    teleop arm --arm paper-2link --q 0.3,-0.2 --qd 1,0 --qdd 0,0 --gravity 0,0,-9.8\n  \
    teleop arm --arm my_arm.urdf --base-link base_link --tip-link tool0 --q ... --json out.json",
    mut_args(number_lists)
)]
pub struct ArmArgs {
    /// A built-in arm (paper-2link, puma560) or a path to a URDF file.
    #[arg(long, value_name = "NAME|FILE.urdf")]
    pub arm: String,
    /// The chain's fixed first link. Default: the URDF's root link.
    #[arg(long, value_name = "LINK")]
    pub base_link: Option<String>,
    /// The chain's last link. Default: the only leaf below the base link.
    #[arg(long, value_name = "LINK")]
    pub tip_link: Option<String>,
    /// Joint positions, comma-separated, one per moving joint (rad or m).
    #[arg(long)]
    pub q: Vec<f64>,
    /// Joint velocities (rad/s or m/s).
    #[arg(long)]
    pub qd: Vec<f64>,
    /// Joint accelerations for the inverse dynamics (rad/s^2 or m/s^2).
    #[arg(long)]
    pub qdd: Vec<f64>,
    /// Gravitational acceleration in the base frame, m/s^2 [default: 0,0,-9.81, URDF's].
    #[arg(long, value_name = "X,Y,Z")]
    pub gravity: Option<Vec<f64>>,
    /// Also write the result as JSON to FILE (keys M, C: lists of rows; C_qd, G, tau_id:
    /// lists; plus arm, base_link, tip_link, joints, gravity, q, qd, qdd).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// The settings `--q`, `--qd`, `--qdd` and `--gravity` share: comma-separated numbers,
/// negative ones allowed; on the first three required, one per moving joint.
fn number_lists(arg: clap::Arg) -> clap::Arg {
    let numbers = |a: clap::Arg| a.allow_negative_numbers(true).value_delimiter(',');
    match arg.get_id().as_str() {
        "q" | "qd" | "qdd" => numbers(arg).value_name("A,B,...").required(true),
        "gravity" => numbers(arg),
        _ => arg,
    }
}

/// What `teleop arm --json` writes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmReport {
    /// The built-in name or file.
    pub arm: String,
    /// The chain's base link.
    pub base_link: String,
    /// The chain's tip link.
    pub tip_link: String,
    /// The moving joints, base first.
    pub joints: Vec<String>,
    /// Gravity used, m/s^2.
    pub gravity: [f64; 3],
    /// The state.
    pub q: Vec<f64>,
    /// See `q`.
    pub qd: Vec<f64>,
    /// See `q`.
    pub qdd: Vec<f64>,
    /// Inertia matrix, rows.
    #[serde(rename = "M")]
    pub m: Vec<Vec<f64>>,
    /// Coriolis matrix, rows.
    #[serde(rename = "C")]
    pub c: Vec<Vec<f64>>,
    /// `C q'`.
    #[serde(rename = "C_qd")]
    pub c_qd: Vec<f64>,
    /// `G`.
    #[serde(rename = "G")]
    pub g: Vec<f64>,
    /// `M q'' + C q' + G` by RNEA.
    pub tau_id: Vec<f64>,
}

/// The report of `arm` at `(q, qd, qdd)` (each of length `arm.dof()`, up to [`MAX_JOINTS`]).
///
/// ```
/// use teleop::arm::{ArmSpec, command::report, load};
/// let arm = load(&ArmSpec { arm: "paper-2link".into(), gravity_mps2: Some([0.0, 0.0, -9.8]), ..ArmSpec::default() }).expect("built-in");
/// let r = report(&arm, &[0.0, 0.0], &[0.0, 0.0], &[0.0, 0.0]).expect("2 joints");
/// assert!((r.g[0] - (15.0 * 0.7 + 5.0 * 0.5) * 9.8).abs() < 1e-12); // eq. 44 at q = 0
/// ```
pub fn report(arm: &ArmModel, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<ArmReport, String> {
    let n = arm.dof();
    for (name, v) in [("--q", q), ("--qd", qd), ("--qdd", qdd)] {
        if v.len() != n {
            return Err(format!(
                "{name} has {} values: the arm {} has {n} moving joints ({})",
                v.len(),
                arm.source,
                arm.joint_names.join(", ")
            ));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(format!("{name} has {x}: every value must be finite"));
        }
    }
    macro_rules! dispatch {
        ($($n:literal)*) => {
            match n {
                $($n => terms::<$n>(arm, q, qd, qdd),)*
                _ => Err(format!("the arm {} has {n} moving joints: allowed is 1 to {MAX_JOINTS}", arm.source)),
            }
        };
    }
    dispatch!(1 2 3 4 5 6 7 8)
}

fn terms<const N: usize>(
    arm: &ArmModel,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<ArmReport, String> {
    let chain: SerialChain<N> = arm.to_chain().map_err(|e| e.to_string())?;
    let (q, qd, qdd) = (
        Vector::<N>::from_column_slice(q),
        Vector::<N>::from_column_slice(qd),
        Vector::<N>::from_column_slice(qdd),
    );
    let (m, c, g) = chain.terms(&q, &qd);
    let rows =
        |x: &rt_core::Matrix<N>| (0..N).map(|i| x.row(i).iter().copied().collect()).collect();
    let list = |x: &Vector<N>| x.iter().copied().collect();
    Ok(ArmReport {
        arm: arm.source.clone(),
        base_link: arm.base_link.clone(),
        tip_link: arm.tip_link.clone(),
        joints: arm.joint_names.clone(),
        gravity: arm.gravity_mps2.into(),
        q: list(&q),
        qd: list(&qd),
        qdd: list(&qdd),
        m: rows(&m),
        c: rows(&c),
        c_qd: list(&(c * qd)),
        g: list(&g),
        tau_id: list(&chain.inverse_dynamics(&q, &qd, &qdd)),
    })
}

fn print_report(r: &ArmReport) {
    println!(
        "arm {} ({} -> {}), gravity {:?} m/s^2",
        r.arm, r.base_link, r.tip_link, r.gravity
    );
    println!("joints: {}", r.joints.join(", "));
    let vec = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:>13.6e}"))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!("q      {}", vec(&r.q));
    println!("qd     {}", vec(&r.qd));
    println!("qdd    {}", vec(&r.qdd));
    for (name, m) in [("M", &r.m), ("C", &r.c)] {
        println!("{name} =");
        for row in m {
            println!("       {}", vec(row));
        }
    }
    println!("C qd   {}", vec(&r.c_qd));
    println!("G      {}", vec(&r.g));
    println!("tau_id {}", vec(&r.tau_id));
}

/// Runs `teleop arm`: exit code 0, or 2 on an input error (message on stderr).
pub fn main(args: &ArmArgs) -> ExitCode {
    let gravity_mps2 = match args.gravity.as_deref() {
        None => None,
        Some(&[x, y, z]) => Some([x, y, z]),
        Some(other) => {
            eprintln!(
                "error: --gravity has {} values: expected three, X,Y,Z in m/s^2",
                other.len()
            );
            return ExitCode::from(2);
        }
    };
    if let Some(g) = gravity_mps2.filter(|g| !g.iter().all(|x| x.is_finite())) {
        eprintln!("error: --gravity {g:?}: every component must be finite");
        return ExitCode::from(2);
    }
    let spec = ArmSpec {
        arm: args.arm.clone(),
        base_link: args.base_link.clone(),
        tip_link: args.tip_link.clone(),
        gravity_mps2,
    };
    let arm = match load(&spec) {
        Ok(arm) => arm,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(e.exit_code());
        }
    };
    let r = match report(&arm, &args.q, &args.qd, &args.qdd) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    print_report(&r);
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&r).expect("a report of finite numbers serialises");
        if let Err(e) = std::fs::write(path, text + "\n") {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}

#[cfg(test)]
mod tests {
    use clap::CommandFactory;

    #[test]
    fn the_help_lists_every_built_in_arm() {
        let help = crate::cli::Cli::command()
            .find_subcommand_mut("arm")
            .expect("teleop arm exists")
            .render_long_help()
            .to_string();
        assert!(
            help.contains("Units:"),
            "--help lost its description:\n{help}"
        );
        for arm in crate::arm::BUILTIN_ARMS {
            assert!(help.contains(arm.name), "--help does not name {}", arm.name);
        }
        let listed = help
            .split("Built-in arms:")
            .nth(1)
            .expect("a list")
            .split('.')
            .next()
            .expect("ends");
        assert_eq!(
            listed.matches('(').count(),
            crate::arm::BUILTIN_ARMS.len(),
            "{listed}"
        );
    }
}
