//! `acld simulate`: the closed loop's time response to an impulse, a step or a tone
//! burst of the scenario's load, with voltage saturation; a CSV and a figure beside it.
//! Also the feedback law from the flags and the scenario's `[control]` table, shared
//! with `acld control`.

use super::args::ModelArgs;
use acld::output::{destination, Destination, Output};
use acld::sweep::fmt_num;
use acld_control::simulate::simulate;
use acld_control::spec::SensorSpec;
use acld_control::{ClosedLoop, ControlTable, Feedback, HostDamping, Input, SimulateOptions};
use acld_report::plots::{colors, render_stack, Dash, Figure, LegendPosition, Line, YScale};
use clap::Args;
use std::io::Write as _;
use std::path::PathBuf;

/// The feedback-law flags of `acld control` and `acld simulate`.
#[derive(Args, Debug, Clone)]
pub struct LawArgs {
    /// The sensor: a position XI (0..1) of the host's transverse displacement w,
    /// `extension` (each patch's own axial extension, collocated) or `slope` (the
    /// slope difference over each patch) [default: the scenario's control.sensor].
    #[arg(long, value_name = "XI|extension|slope", allow_negative_numbers = true)]
    pub sensor: Option<String>,
    /// Proportional gain KP on every patch (V per sensor unit: V/m for w) [default: the
    /// scenario's control.kp, else 0]. With --kp or --kd the law is PD (a rational
    /// controller of the table is replaced).
    #[arg(long, value_name = "KP", allow_negative_numbers = true)]
    pub kp: Option<f64>,
    /// Derivative gain KD on every patch (V s per sensor unit: V s/m for w) [default:
    /// the scenario's control.kd, else 0].
    #[arg(long, value_name = "KD", allow_negative_numbers = true)]
    pub kd: Option<f64>,
    /// Loop bandwidth (Hz): a first-order low-pass on the sensor signal [default: the
    /// scenario's control.cutoff_hz, else none].
    #[arg(long, value_name = "HZ", allow_negative_numbers = true)]
    pub cutoff: Option<f64>,
}

/// The `[control]` table of SCENARIO (an embedded scenario has none).
pub fn control_table(name: &str) -> Result<Option<ControlTable>, String> {
    if acld::core::scenarios::names().any(|n| n == name) {
        return Ok(None);
    }
    let text = std::fs::read_to_string(name).map_err(|e| format!("cannot read {name}: {e}"))?;
    acld_control::spec::from_scenario_toml(&text).map_err(|e| format!("{name}: {e}"))
}

/// The law: the table, each key overridden by its flag; without either, zero gains.
pub fn feedback(
    law: &LawArgs,
    table: Option<ControlTable>,
    n_patches: usize,
) -> Result<Feedback, String> {
    if n_patches == 0 {
        return Err("the scenario has no [[patch]]: feedback needs at least one".into());
    }
    for (flag, v) in [("--kp", law.kp), ("--kd", law.kd)] {
        if let Some(v) = v {
            if !(v.is_finite() && v.abs() <= acld_control::spec::MAX_GAIN) {
                return Err(format!(
                    "invalid input: `{flag}` = {v}; allowed: a finite gain of magnitude at most {:e}",
                    acld_control::spec::MAX_GAIN
                ));
            }
        }
    }
    if let Some(f) = law.cutoff {
        acld::core::layout::check_frequency("--cutoff", f).map_err(|e| e.to_string())?;
    }
    let mut t = table.unwrap_or_default();
    if let Some(s) = &law.sensor {
        t.sensor = Some(match s.as_str() {
            "extension" | "slope" => SensorSpec::Named(s.clone()),
            _ => match s.parse::<f64>() {
                Ok(xi) if xi.is_finite() && (0.0..=1.0).contains(&xi) => SensorSpec::Position(xi),
                _ => {
                    return Err(format!(
                        "invalid input: `--sensor` = {s}; allowed: a position xi from 0 to 1, `extension` or `slope`"
                    ))
                }
            },
        });
    }
    if law.cutoff.is_some() {
        t.cutoff_hz = law.cutoff;
    }
    if law.kp.is_some() || law.kd.is_some() {
        if !t.rational.is_empty() {
            t.rational.clear();
            t.kp = None;
            t.kd = None;
        }
        if let Some(v) = law.kp {
            t.kp = Some(vec![v]);
        }
        if let Some(v) = law.kd {
            t.kd = Some(vec![v]);
        }
    }
    if t.kp.is_none() && t.kd.is_none() && t.rational.is_empty() {
        t.kp = Some(vec![0.0]);
    }
    t.feedback(n_patches).map_err(|e| e.to_string())
}

/// One line on the law.
pub fn describe(fb: &Feedback) -> String {
    let l = &fb.loops[0];
    let same = fb.loops.iter().all(|m| m == l);
    let law = match (&l.rational, same) {
        (Some(r), true) => format!(
            "V = -H(s) y, H = {} prod(s - z) / prod(s - p) with {} zeros, {} poles",
            r.gain,
            r.zeros.len(),
            r.poles.len()
        ),
        (Some(_), false) => "V_k = -H_k(s) y_k, one rational controller per patch".into(),
        (None, true) => format!("V = -({} y + {} dy/dt)", l.kp, l.kd),
        (None, false) => format!(
            "V_k = -(KP_k y + KD_k dy/dt), KP = {:?}, KD = {:?}",
            fb.loops.iter().map(|m| m.kp).collect::<Vec<_>>(),
            fb.loops.iter().map(|m| m.kd).collect::<Vec<_>>()
        ),
    };
    let sensor = if fb.single_sensor() {
        l.sensor.describe()
    } else {
        "each patch's own sensor".into()
    };
    format!(
        "feedback {law}, y = {sensor}{}",
        fb.cutoff_hz
            .map_or(String::new(), |c| format!(", low-pass at {c} Hz"))
    )
}

/// Arguments of `acld simulate`.
#[derive(Args, Debug)]
pub struct SimulateArgs {
    #[command(flatten)]
    model: ModelArgs,
    #[command(flatten)]
    law: LawArgs,
    /// The load's time function, times the scenario's pressure and point forces:
    /// `impulse` (F delta(t), 1 s times the amplitude), `step` (F from t = 0) or
    /// `burst:F,CYCLES` (F sin(2 pi F t) for CYCLES periods, then 0).
    #[arg(long, value_name = "impulse|step|burst:F,CYCLES")]
    input: String,
    /// Simulated time (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    duration: f64,
    /// Output step (s) [default: 5e-5 (20 kHz), 40 samples a period for a burst]. The
    /// discretization is exact at any step; saturation is decided at each step.
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    step: Option<f64>,
    /// The CSV (`-` for standard output). The figure goes beside it, as FILE.svg.
    #[arg(long, value_name = "FILE.csv")]
    out: PathBuf,
    /// No figure.
    #[arg(long)]
    no_figure: bool,
}

fn input(text: &str) -> Result<Input, String> {
    let bad = || {
        format!("invalid input: `--input` = {text}; allowed: impulse, step or burst:F,CYCLES (F in Hz > 0, CYCLES > 0), e.g. burst:30,5")
    };
    match text {
        "impulse" => Ok(Input::Impulse),
        "step" => Ok(Input::Step),
        _ => {
            let rest = text.strip_prefix("burst:").ok_or_else(bad)?;
            let (f, c) = rest.split_once(',').ok_or_else(bad)?;
            let freq_hz: f64 = f.trim().parse().map_err(|_| bad())?;
            let cycles: f64 = c.trim().parse().map_err(|_| bad())?;
            if !(freq_hz.is_finite() && freq_hz > 0.0 && cycles.is_finite() && cycles > 0.0) {
                return Err(bad());
            }
            Ok(Input::Burst { freq_hz, cycles })
        }
    }
}

/// Runs `acld simulate`.
pub fn run(args: &SimulateArgs) -> Result<(), String> {
    let input = input(&args.input)?;
    let layout = super::commands::state_space_layout(&args.model, "simulate")?;
    let table = control_table(&args.model.scenario)?;
    let fb = feedback(&args.law, table, layout.patches().len())?;
    let cl = ClosedLoop::new(&layout, fb, HostDamping::Reject).map_err(|e| e.to_string())?;
    let opts = SimulateOptions {
        input,
        duration_s: args.duration,
        step_s: args
            .step
            .unwrap_or_else(|| SimulateOptions::default_step(&input)),
        max_voltage: layout.max_voltages().unwrap_or_default(),
    };
    // Where the figure goes, checked before the work.
    let figure = match destination(&args.out)
        .map_err(|e| format!("cannot write `--out` {}: {e}", args.out.display()))?
    {
        Destination::Replace(p) if !args.no_figure => Some(p.with_extension("svg")),
        _ => None,
    };
    if let Some(p) = &figure {
        super::commands::check_figure_beside("--out", &args.out, p)?;
    }
    let verdict = cl.stability(1.0).map_err(|e| e.to_string())?;
    let max_re = verdict.max_real_part;
    let quiet = super::commands::quiet();
    if !quiet {
        eprintln!("{}", describe(&cl.feedback));
    }
    // A warning, shown with --quiet too.
    if !verdict.stable {
        eprintln!("warning: the closed loop is unstable (largest real part {max_re:.6e} rad/s): the response grows");
    }
    let r = simulate(&cl, &opts).map_err(|e| e.to_string())?;
    let np = r.voltage.len();
    let mut out = Output::create(&args.out)
        .map_err(|e| format!("cannot write {}: {e}", args.out.display()))?;
    let mut head = String::from("time_s,load_factor");
    for k in 1..=np {
        head += &format!(",y{k}");
    }
    for k in 1..=np {
        head += &format!(",v{k}_v");
    }
    head +=
        ",kinetic_energy_j,stored_energy_j,load_work_j,actuator_work_j,dissipated_j,balance_j\n";
    let io = |e: std::io::Error| format!("cannot write {}: {e}", args.out.display());
    out.write_all(head.as_bytes()).map_err(io)?;
    let mut line = String::with_capacity(256);
    for i in 0..r.time_s.len() {
        use std::fmt::Write as _;
        line.clear();
        // Shortest round-trip digits, exponent form outside 1e-4..1e6; no "-0".
        let num = |x: f64| fmt_num(x + 0.0);
        let _ = write!(line, "{},{}", num(r.time_s[i]), num(r.load_factor[i]));
        for k in 0..np {
            let _ = write!(line, ",{}", num(r.sensor[k][i]));
        }
        for k in 0..np {
            let _ = write!(line, ",{}", num(r.voltage[k][i]));
        }
        let _ = writeln!(
            line,
            ",{},{},{},{},{},{}",
            num(r.kinetic_energy_j[i]),
            num(r.stored_energy_j[i]),
            num(r.load_work_j[i]),
            num(r.actuator_work_j[i]),
            num(r.dissipated_j[i]),
            num(r.balance_j(i))
        );
        out.write_all(line.as_bytes()).map_err(io)?;
    }
    if let Some(p) = &figure {
        let svg = time_figure(&r, &cl.feedback)?;
        acld::output::write_atomic(p, svg.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", p.display()))?;
    }
    out.commit().map_err(io)?;
    if !quiet {
        let last = r.time_s.len() - 1;
        let scale = r
            .load_work_j
            .iter()
            .chain(&r.actuator_work_j)
            .fold(0.0f64, |a, x| a.max(x.abs()));
        eprintln!(
            "{} samples of {} states (exact discretization, matrix exponential); {} steps saturated; energy balance at the end {:.3e} J of {:.3e} J",
            r.time_s.len(),
            r.n_states,
            r.saturated_steps,
            r.balance_j(last),
            scale
        );
        let shown = if args.out.as_os_str() == "-" {
            "standard output".to_string()
        } else {
            args.out.display().to_string()
        };
        match &figure {
            Some(p) => eprintln!("wrote {shown} and {}", p.display()),
            None => eprintln!("wrote {shown}"),
        }
    }
    Ok(())
}

/// Three panels: the sensor output, the voltages, the energies.
fn time_figure(r: &acld_control::TimeResponse, fb: &Feedback) -> Result<String, String> {
    let t0 = 0.0;
    let t1 = r.time_s.last().cloned().unwrap_or(1.0).max(1e-12);
    let unit = match fb.loops[0].sensor {
        acld_control::Sensor::SlopeDifference { .. } => "rad",
        _ => "m",
    };
    let sensors: Vec<(String, Vec<(f64, f64)>)> = if fb.single_sensor() {
        vec![(
            format!("y = {}", fb.loops[0].sensor.describe()),
            r.time_s
                .iter()
                .cloned()
                .zip(r.sensor[0].iter().cloned())
                .collect(),
        )]
    } else {
        (0..r.sensor.len())
            .map(|k| {
                (
                    format!("y{} = {}", k + 1, fb.loops[k].sensor.describe()),
                    r.time_s
                        .iter()
                        .cloned()
                        .zip(r.sensor[k].iter().cloned())
                        .collect(),
                )
            })
            .collect()
    };
    let volts: Vec<(String, Vec<(f64, f64)>)> = (0..r.voltage.len())
        .map(|k| {
            (
                format!("V{} (patch {})", k + 1, k + 1),
                r.time_s
                    .iter()
                    .cloned()
                    .zip(r.voltage[k].iter().cloned())
                    .collect(),
            )
        })
        .collect();
    let series = |v: &[f64]| -> Vec<(f64, f64)> {
        r.time_s.iter().cloned().zip(v.iter().cloned()).collect()
    };
    let energies = vec![
        (
            "stored (kinetic + strain)".to_string(),
            series(&r.stored_energy_j),
        ),
        ("work of the load".to_string(), series(&r.load_work_j)),
        (
            "work of the actuators".to_string(),
            series(&r.actuator_work_j),
        ),
        (
            "dissipated in the core".to_string(),
            series(&r.dissipated_j),
        ),
    ];
    let sets = [
        ("Sensor output", format!("y ({unit})"), sensors),
        ("Voltage", "V (V)".to_string(), volts),
        ("Energies", "energy (J)".to_string(), energies),
    ];
    let palette = [
        colors::PAPER,
        colors::PASSIVE,
        colors::BARE,
        colors::MAX,
        colors::OTHER,
    ];
    let panels: Vec<Figure> = sets
        .into_iter()
        .enumerate()
        .map(|(n, (title, ylabel, set))| {
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            for (_, s) in &set {
                for &(_, y) in s {
                    if y.is_finite() {
                        lo = lo.min(y);
                        hi = hi.max(y);
                    }
                }
            }
            if !(lo.is_finite() && hi.is_finite()) {
                (lo, hi) = (-1.0, 1.0);
            }
            if hi - lo <= 1e-300 + 1e-12 * hi.abs().max(lo.abs()) {
                let d = hi.abs().max(1e-12);
                lo -= d;
                hi += d;
            }
            let pad = 0.05 * (hi - lo);
            let mut f = Figure::new(title, "time (s)", &ylabel, YScale::Linear);
            f.x_range = Some((t0, t1));
            f.y_range = Some((lo - pad, hi + pad));
            for (i, (name, s)) in set.into_iter().enumerate() {
                f.lines.push(Line {
                    label: name,
                    points: s.into_iter().map(|(t, y)| (t, Some(y))).collect(),
                    color: palette[i % palette.len()],
                    dash: Dash::Solid,
                    width: 1,
                });
            }
            f.legend = if n == 2 {
                LegendPosition::MiddleRight
            } else {
                LegendPosition::UpperRight
            };
            f
        })
        .collect();
    render_stack("", (900, 1000), &panels).map_err(|e| format!("figure: {e}"))
}
