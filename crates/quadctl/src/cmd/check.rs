//! `quadctl check`: the paper's gain conditions (82) and (46) along the reference.

use std::process::ExitCode;

use anyhow::Result;

use crate::common::*;

/// Exit code of `quadctl check` when a condition is violated (like `cargo fmt --check`; 1 stays
/// "bad input", 2 "a run stopped by a guard").
pub(crate) const CHECK_VIOLATED: u8 = 3;

pub(crate) fn check_cmd(scenario: &str, over: &Overrides) -> Result<ExitCode> {
    let sc = load_with(scenario, over)?;
    let conds = quadctl_sim::check::check(&sc)?;
    if crate::ui::ui().json {
        crate::ui::print_json(&serde_json::json!({
            "scenario": sc.name,
            "conditions": conds.iter().map(|c| serde_json::json!({
                "name": c.name,
                "sup": c.sup,
                "sup_rate": c.sup_rate,
                "bound": c.bound,
                "gain": c.gain,
                "margin": c.margin,
                "holds": c.holds,
                "suggested": c.suggested,
            })).collect::<Vec<_>>(),
            "zddot_jump_s": quadctl_sim::check::zddot_jump_s(&sc),
        }));
        let violated = conds.iter().filter(|c| !c.holds).count();
        return Ok(if violated == 0 {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(CHECK_VIOLATED)
        });
    }
    println!(
        "{}: the paper's sufficient conditions along the reference (nominal plant and disturbances)",
        sc.name
    );
    println!(
        "{:<36} {:>10} {:>10} {:>10} {:>8} {:>9}  {:<7} {:>9}",
        "condition", "‖·‖∞", "‖d/dt‖∞", "bound", "gain", "margin", "verdict", "suggest"
    );
    // Three decimals, in exponent form beyond [1e-4, 1e16) (a gain of 1e300 printed 301 digits).
    let n = |x: f64, d: usize| quadctl_sim::text::num_prec(x, d);
    for c in &conds {
        println!(
            "{:<36} {:>10} {:>10} {:>10} {:>8} {:>9}  {:<7} {:>9}",
            c.name,
            n(c.sup, 3),
            n(c.sup_rate, 3),
            n(c.bound, 3),
            n(c.gain, 3),
            n(c.margin, 3),
            if c.holds { "holds" } else { "VIOLATED" },
            n(c.suggested, 1)
        );
    }
    if let Some(t) = quadctl_sim::check::zddot_jump_s(&sc) {
        println!(
            "note: z̈_d jumps at t = {t} s (R9 makes z_d only C¹); the resulting impulse in Ṅ_zd is outside (82) and left out."
        );
    }
    println!(
        "(46): the desired-trajectory part, τ̄_d = n_d + ½B_vd⁻ᵀτ_d with n_d of (34) as erratum R17 corrects it (n_d = ½B_vd⁻ᵀN(ω_d) − ½Jω̇_d − ½S(ω_d)Jω_d)."
    );
    let violated: Vec<&str> = conds
        .iter()
        .filter(|c| !c.holds)
        .map(|c| c.name.as_str())
        .collect();
    if violated.is_empty() {
        Ok(ExitCode::SUCCESS)
    } else {
        eprintln!(
            "quadctl check: {} condition(s) violated: {} (exit {CHECK_VIOLATED})",
            violated.len(),
            violated.join(", ")
        );
        Ok(ExitCode::from(CHECK_VIOLATED))
    }
}
