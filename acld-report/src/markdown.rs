//! `report.md`: the claims table, what differs and why, and per scenario the
//! natural frequencies, the mode-band numbers and the figures (relative links).

use crate::paper::BEAMS;
use crate::plots::tick;
use crate::summary::{GridSummary, Levels, ModeBand, ScenarioSummary, Summary, SwitchBand};
use std::fmt::Write as _;

fn o(x: Option<f64>) -> String {
    x.map_or_else(|| "-".into(), tick)
}

fn cell(s: &str) -> String {
    s.replace('|', "\\|")
}

fn band(b: &Option<SwitchBand>) -> String {
    match b {
        None => "-".into(),
        Some(b) => format!(
            "{}-{} Hz ({} Hz); {} → {} V",
            b.from_hz,
            b.to_hz,
            b.width_hz,
            o(b.voltage_at_start_v),
            o(b.voltage_at_end_v)
        ),
    }
}

fn levels(l: &Levels) -> String {
    format!(
        "{} / {} / {} / {}",
        o(l.bare),
        o(l.passive),
        o(l.paper),
        o(l.max)
    )
}

fn mode_table(s: &mut String, modes: &[ModeBand]) {
    let _ = writeln!(
        s,
        "| mode | f_n (Hz) | band (Hz) | peak KE bare / passive / paper / max (dB re 1e-12 J) | KE reduction bare→passive, passive→paper, passive→max (dB) | peak SWL bare / passive / paper / max (dB re 1e-12 W) | SWL reduction bare→passive, passive→paper, passive→max (dB) | switched on, paper's rule | switched on, true maximum | paper's root is the max |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for m in modes {
        let k = &m.ke_reduction_db;
        let w = &m.swl_reduction_db;
        let _ = writeln!(
            s,
            "| {} | {} | {}-{} | {} | {}, {}, {} | {} | {}, {}, {} | {} | {} | {} |",
            m.mode,
            m.natural_hz,
            m.band_hz.0,
            m.band_hz.1,
            levels(&m.ke_peak_db),
            o(k.bare_to_passive),
            o(k.passive_to_paper),
            o(k.passive_to_max),
            levels(&m.swl_peak_db),
            o(w.bare_to_passive),
            o(w.passive_to_paper),
            o(w.passive_to_max),
            band(&m.switched_on_paper),
            band(&m.switched_on_max),
            m.paper_root_is_max_share
                .map_or_else(|| "-".into(), |x| format!("{:.0}%", 100.0 * x)),
        );
    }
}

fn figure(s: &mut String, alt: &str, path: &str) {
    let _ = writeln!(s, "![{alt}]({path})\n");
}

fn find<'a>(sum: &'a Summary, name: &str) -> Option<&'a ScenarioSummary> {
    sum.scenarios.iter().find(|x| x.name == name)
}

/// The whole report.
pub fn report(sum: &Summary) -> String {
    report_with(sum, "")
}

/// [`report`] with `validation_extra` (markdown computed by the caller, e.g. the
/// patch-slide figure and its sentence) at the end of the validation section.
pub fn report_with(sum: &Summary, validation_extra: &str) -> String {
    let mut s = String::new();
    let g = sum.grid;
    let _ = writeln!(
        s,
        "# acld: reproduction of *Active structural acoustics control of beams using active constrained layer damping through loss factor maximization*\n"
    );
    let _ = writeln!(
        s,
        "Written by `acld reproduce` (acld {}), from the model of `docs/model.md` with the embedded scenarios unchanged. \
         Sweep: {} to {} Hz in steps of {} Hz; uniform pressure 1 Pa; kinetic energy in dB re 1e-12 J, sound power in dB re 1e-12 W. \
         \"Active\" is the paper's root rule (the smaller-magnitude root of Eq. 23); the true maximum of the loss factor (the top generalized eigenvector) is shown beside it. \
         The numbers below are in `summary.json`; every curve is in the scenario's `sweep.csv`.\n",
        sum.acld_version, g.from_hz, g.to_hz, g.step_hz
    );
    let _ = writeln!(
        s,
        "Switched-on band: {}. Mode band: around each treated natural frequency below {} Hz, halfway to its neighbours. Reductions compare peak levels inside the mode band.\n",
        sum.switch_on_criterion, g.to_hz
    );

    let _ = writeln!(s, "## The paper's claims beside acld\n");
    let _ = writeln!(s, "| topic | paper | acld | comment |\n|---|---|---|---|");
    for c in &sum.claims {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} |",
            cell(&c.topic),
            cell(&c.paper),
            cell(&c.acld),
            cell(&c.comment)
        );
    }
    s.push('\n');

    differences(&mut s, sum);

    if let Some(v) = &sum.validation {
        let _ = writeln!(s, "## Validation (Section 3.1, Fig. 5)\n");
        let _ = writeln!(
            s,
            "| mode | acld (Hz) | paper's model (Hz) | difference | experiment (Hz) | difference | FRF peak (Hz) |\n|---|---|---|---|---|---|---|"
        );
        for i in 0..v.acld_hz.len().min(2) {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {:+.1}% | {} | {:+.1}% | {} |",
                i + 1,
                v.acld_hz[i],
                v.paper_model_hz[i],
                v.vs_paper_model_pct[i],
                v.experiment_hz[i],
                v.vs_experiment_pct[i],
                v.frf_peaks_hz.get(i).map_or("-".into(), |f| f.to_string())
            );
        }
        s.push('\n');
        figure(
            &mut s,
            "Fig. 5: tip displacement per volt of the validation cantilever",
            "validation/fig05-frf.svg",
        );
        s.push_str(validation_extra);
    }

    for (name, label, figs) in BEAMS {
        let Some(sc) = find(sum, name) else { continue };
        let _ = writeln!(s, "## {} beam (`{}`)\n", capital(label), name);
        let _ = writeln!(s, "{}\n", sc.description);
        scenario_body(&mut s, sc);
        mode_table(&mut s, &sc.modes);
        s.push('\n');
        figure(
            &mut s,
            &format!("Fig. {}: control voltage and electric field", figs[0]),
            &format!("{name}/fig{:02}-voltage.svg", figs[0]),
        );
        figure(
            &mut s,
            &format!("Fig. {}: loss factor", figs[1]),
            &format!("{name}/fig{:02}-loss-factor.svg", figs[1]),
        );
        figure(
            &mut s,
            "The paper's root rule against the true maximum",
            &format!("{name}/paper-rule-vs-max.svg"),
        );
        figure(
            &mut s,
            &format!("Fig. {}: kinetic energy", figs[2]),
            &format!("{name}/fig{:02}-kinetic-energy.svg", figs[2]),
        );
        figure(
            &mut s,
            &format!("Fig. {}: sound power", figs[3]),
            &format!("{name}/fig{:02}-sound-power.svg", figs[3]),
        );
    }
    let _ = writeln!(s, "## Second variation (Fig. 12)\n");
    let _ = writeln!(
        s,
        "Real part of d²η/dV*dV at the paper's voltage for the three beams, on a signed logarithmic axis: negative where the paper's root is a maximum, positive where it is a minimum.\n"
    );
    figure(
        &mut s,
        "Fig. 12: second variation",
        "fig12-second-variation.svg",
    );

    let _ = writeln!(s, "## Files\n");
    for sc in &sum.scenarios {
        for f in &sc.files {
            let _ = writeln!(s, "- [`{f}`]({f})");
        }
    }
    let _ = writeln!(
        s,
        "- [`fig12-second-variation.svg`](fig12-second-variation.svg)"
    );
    let _ = writeln!(s, "- [`summary.json`](summary.json)");
    s
}

/// Natural frequencies, the damped-modes table, the paper's-root share and the
/// failures of one scenario.
fn scenario_body(s: &mut String, sc: &ScenarioSummary) {
    let nat: Vec<String> = sc
        .natural_frequencies_hz
        .iter()
        .map(|f| format!("{f:.2}"))
        .collect();
    let bare: Vec<String> = sc
        .bare_natural_frequencies_hz
        .iter()
        .map(|f| format!("{f:.2}"))
        .collect();
    let _ = writeln!(
        s,
        "Natural frequencies, treated beam: {} Hz. Bare beam: {} Hz.\n",
        nat.join(", "),
        bare.join(", ")
    );
    if !sc.damped_modes.is_empty() {
        let _ = writeln!(
            s,
            "Damped modes of the passive treatment (complex eigenvalue at the mode's own frequency; modal-strain-energy estimate beside it):\n"
        );
        let _ = writeln!(s, "| mode | f (Hz) | loss factor | MSE estimate |");
        let _ = writeln!(s, "| --- | --- | --- | --- |");
        for (i, m) in sc.damped_modes.iter().enumerate() {
            let _ = writeln!(
                s,
                "| {} | {:.2} | {:.4} | {:.4} |",
                i + 1,
                m.freq_hz,
                m.loss_factor,
                m.mse_loss_factor
            );
        }
        let _ = writeln!(s);
    }
    if let Some(share) = sc.paper_root_is_max_share {
        let _ = writeln!(
            s,
            "The paper's root is the maximum of the loss factor at {:.0}% of the frequencies and the minimum at the rest.\n",
            100.0 * share
        );
    }
    if let Some(f) = &sc.failures {
        let _ = writeln!(s, "Failures in the sweep: {f}.\n");
    }
}

/// `report.md` of `acld study`: one scenario, any layout. `figures` are
/// `(caption, file)` pairs relative to the report; `extra` is appended (e.g. the
/// strategy comparison).
pub fn study(
    sc: &ScenarioSummary,
    grid: GridSummary,
    figures: &[(String, String)],
    extra: &str,
) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# acld study: `{}`\n", sc.name);
    let _ = writeln!(s, "{}\n", sc.description);
    let patches: Vec<String> = sc
        .patches
        .iter()
        .enumerate()
        .map(|(i, (a, b))| format!("patch {}: xi {a}-{b}", i + 1))
        .collect();
    let _ = writeln!(
        s,
        "Written by `acld study` (acld {}). Boundary: {}; {}. Sweep: {} to {} Hz in steps of {} Hz; \
         kinetic energy in dB re 1e-12 J, sound power in dB re 1e-12 W. The strategies: passive (V = 0), \
         the paper's rule (the smaller root of Eq. 23; one patch only, without limits), the maximum loss factor, \
         and the voltages that minimize the kinetic energy and the sound power (under the same limits). \
         Every curve is in `sweep.csv`, the numbers in `summary.json`.\n",
        env!("CARGO_PKG_VERSION"),
        sc.boundary,
        patches.join(", "),
        grid.from_hz,
        grid.to_hz,
        grid.step_hz
    );
    scenario_body(&mut s, sc);
    mode_table(&mut s, &sc.modes);
    s.push('\n');
    for (caption, file) in figures {
        figure(&mut s, caption, file);
    }
    s.push_str(extra);
    let _ = writeln!(s, "## Files\n");
    for f in &sc.files {
        let _ = writeln!(s, "- [`{f}`]({f})");
    }
    let _ = writeln!(s, "- [`summary.json`](summary.json)");
    s
}

fn capital(s: &str) -> String {
    let mut c = s.chars();
    c.next()
        .map(|f| f.to_uppercase().collect::<String>() + c.as_str())
        .unwrap_or_default()
}

fn differences(s: &mut String, sum: &Summary) {
    let _ = writeln!(s, "## Where acld differs from the paper, and why\n");
    let ss = find(sum, "paper-ss");
    if let Some(sc) = ss {
        if let (Some(t), Some(b)) = (
            sc.natural_frequencies_hz.first(),
            sc.bare_natural_frequencies_hz.first(),
        ) {
            let _ = writeln!(
                s,
                "- **Natural frequencies of the treated beams.** acld's treated simply supported beam has its first mode at {t:.1} Hz \
                 (the bare beam: {b:.1} Hz), while the paper's first-mode voltage plateau (74 to 84 Hz) places it near 79 Hz. \
                 The 0.762 mm PZT (7600 kg/m³) over the middle 40% nearly doubles the mass per length there, while the soft ISD 112 core \
                 (G' of order 1 MPa) couples the PZT's stiffness to the host only weakly, so the treated beam is heavier but hardly stiffer. \
                 `docs/model.md` states the model the paper describes; the inputs are not tuned to move the modes. \
                 All band positions (and with them the voltages, which scale with the response) shift accordingly."
            );
        }
    }
    if let Some(v) = &sum.validation {
        if v.acld_hz.len() >= 2 {
            let _ = writeln!(
                s,
                "- **Validation frequencies.** acld gives {} and {} Hz for the validation cantilever against the paper's model {} and {} Hz \
                 ({:+.1}% and {:+.1}%) and the experiment {} and {} Hz ({:+.1}% and {:+.1}%). The paper gives no patch position beyond \
                 \"about 40% of the length near the clamped end\"; `docs/model.md` fixes it at xi 0-0.4 and it is not tuned (`docs/model.md` section 16).",
                v.acld_hz[0], v.acld_hz[1], v.paper_model_hz[0], v.paper_model_hz[1],
                v.vs_paper_model_pct[0], v.vs_paper_model_pct[1],
                v.experiment_hz[0], v.experiment_hz[1], v.vs_experiment_pct[0], v.vs_experiment_pct[1]
            );
        }
    }
    let shares: Vec<String> = sum
        .scenarios
        .iter()
        .filter(|sc| sc.name != crate::paper::VALIDATION)
        .filter_map(|sc| {
            sc.paper_root_is_max_share
                .map(|x| format!("{} {:.0}%", sc.name, 100.0 * x))
        })
        .collect();
    let _ = writeln!(
        s,
        "- **The paper's root rule is not the maximum.** The smaller-magnitude root of Eq. 23 is the maximum of the loss factor only in bands \
         around the resonances (share of frequencies: {}); elsewhere it is the minimum, which is why the paper's active loss factor falls \
         below the passive one off resonance. The true maximum (the top generalized eigenvector, `docs/model.md` section 8) is never below passive; \
         the figures show both and the `paper-rule-vs-max` figures shade where each holds.",
        shares.join(", ")
    );
    let _ = writeln!(
        s,
        "- **The true maximum is not the quietest.** The loss factor is a ratio (dissipation over the host's bending energy), so its maximizer \
         can drive the beam: in the simply supported beam its voltage grows to hundreds of volts near 145 Hz and the kinetic energy and sound \
         power peak there. The paper's rule, which is the maximum only near the resonances, does not show this; the peak reductions of the \
         true maximum in the tables include such peaks."
    );
    let _ = writeln!(
        s,
        "- **Reference levels.** Kinetic energy is the host's time-averaged flexural energy and sound power the time-averaged far-field power \
         (`docs/model.md` sections 11 and 16); the \"no damping\" curves are the bare beam with eta_b = 1e-3. The paper does not state its dB \
         references or averaging, so absolute levels may differ by a constant; reductions do not.\n"
    );
}
