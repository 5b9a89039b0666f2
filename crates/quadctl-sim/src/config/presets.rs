//! Named scenarios embedded in the binary (`presets/*.toml`).

use crate::config::{LawConfig, Scenario, Xian2015Config};
use crate::error::ConfigError;

/// `(name, TOML text)` of every preset, the paper's first.
pub const PRESETS: &[(&str, &str)] = &[
    ("xian2015", include_str!("../../presets/xian2015.toml")),
    (
        "xian2015-literal",
        include_str!("../../presets/xian2015-literal.toml"),
    ),
    (
        "xian2015-corrected",
        include_str!("../../presets/xian2015-corrected.toml"),
    ),
    (
        "xian2015-realistic",
        include_str!("../../presets/xian2015-realistic.toml"),
    ),
    (
        "hover-gust",
        include_str!("../../presets/trajectories/hover-gust.toml"),
    ),
    ("step", include_str!("../../presets/trajectories/step.toml")),
    (
        "circle",
        include_str!("../../presets/trajectories/circle.toml"),
    ),
    (
        "figure8",
        include_str!("../../presets/trajectories/figure8.toml"),
    ),
    (
        "figure8-fast",
        include_str!("../../presets/trajectories/figure8-fast.toml"),
    ),
    (
        "waypoints",
        include_str!("../../presets/trajectories/waypoints.toml"),
    ),
];

/// The trajectory presets, in the order of `quadctl compare --suite trajectories`:
/// the paper's vehicle on the 6-DOF plant, a 1 kHz sampled controller, the paper's law inside
/// the output-feedback position loop.
pub const TRAJECTORIES: &[&str] = &[
    "hover-gust",
    "step",
    "circle",
    "figure8",
    "figure8-fast",
    "waypoints",
];

/// The three variants of the paper's scenario that `quadctl reproduce` runs, in report order.
pub const REPRODUCE: &[&str] = &["xian2015-literal", "xian2015-corrected", "xian2015"];

/// The realistic variant that `quadctl reproduce` studies after the paper's three.
pub const REALISTIC: &str = "xian2015-realistic";

/// The TOML text of a preset.
pub fn text(name: &str) -> Option<&'static str> {
    PRESETS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// Loads a preset with overrides (`key=value`, TOML values, as `quadctl --set`). Unknown keys
/// and ill-typed values are errors here; value ranges are checked by `Scenario::validate` (and by
/// `build`, which every run goes through).
///
/// ```
/// let sc = quadctl_sim::presets::load("xian2015", &["controller.k1z_n=28".to_string()])?;
/// assert_eq!(sc.name, "xian2015");
/// // A bad override names the key and the value.
/// let err = quadctl_sim::presets::load("xian2015", &["plant.mass_kg=-1".to_string()])?
///     .validate()
///     .unwrap_err();
/// assert!(err.to_string().contains("plant.mass_kg"));
/// # Ok::<(), quadctl_sim::ConfigError>(())
/// ```
pub fn load(name: &str, overrides: &[String]) -> Result<Scenario, ConfigError> {
    let t = text(name).ok_or_else(|| ConfigError::UnknownPreset(name.to_string()))?;
    Scenario::from_toml_with(t, overrides)
}

/// The gains of the paper's controller in the `xian2015` preset (what a comparison flies when the
/// scenario does not fly the paper's controller itself).
pub fn paper_law() -> Xian2015Config {
    match load("xian2015", &[])
        .expect("the embedded xian2015 preset loads")
        .controller
        .law
    {
        LawConfig::Xian2015Ofb(c) => c,
        _ => unreachable!("the xian2015 preset flies the paper's controller"),
    }
}

/// [`paper_law`] moved to the vehicle of `plant` by the similarity rule (`docs/vehicles.md`):
/// `torque_scale = diag(J)/diag(J_paper)`, `force_scale = m/m_paper`, `m̂` scaled by the same
/// `r`. On the paper's vehicle, `paper_law()` itself.
pub fn paper_law_for(plant: &crate::config::PlantConfig) -> Xian2015Config {
    let mut c = paper_law();
    crate::config::transfer::scale_xian(
        &mut c,
        crate::config::transfer::Similarity::between(
            (
                crate::config::tuned::MASS_KG,
                crate::config::tuned::INERTIA_KG_M2,
            ),
            (plant.mass_kg, plant.inertia_kg_m2),
        ),
    );
    c
}

/// Campaign presets (`presets/campaigns/*.toml`).
pub const CAMPAIGNS: &[(&str, &str)] = &[
    (
        "robustness-paper",
        include_str!("../../presets/campaigns/robustness-paper.toml"),
    ),
    (
        "roa-attitude",
        include_str!("../../presets/campaigns/roa-attitude.toml"),
    ),
    (
        "robustness-figure8",
        include_str!("../../presets/campaigns/robustness-figure8.toml"),
    ),
];

/// The TOML text of a campaign preset.
pub fn campaign_text(name: &str) -> Option<&'static str> {
    CAMPAIGNS.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}
