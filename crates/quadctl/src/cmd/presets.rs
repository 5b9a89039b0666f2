//! `quadctl presets` and `quadctl show`: the embedded scenarios and campaigns.

use std::process::ExitCode;

use anyhow::Result;
use quadctl_sim::config::Scenario;
use quadctl_sim::presets;

/// `quadctl presets`: every embedded scenario and campaign, with its description.
pub(crate) fn presets_cmd() -> Result<ExitCode> {
    println!("scenarios (quadctl run/sweep/compare/check):");
    for (name, text) in presets::PRESETS {
        let sc = Scenario::from_toml(text)?;
        println!("  {name:<20} {}", sc.description);
    }
    println!("campaigns (quadctl campaign):");
    for (name, text) in presets::CAMPAIGNS {
        let c = quadctl_sim::campaign::CampaignConfig::from_toml(text)?;
        println!("  {name:<20} {} runs: {}", c.runs, c.description);
    }
    Ok(ExitCode::SUCCESS)
}

/// `quadctl show PRESET`: the preset's TOML as embedded.
pub(crate) fn show_cmd(preset: &str) -> Result<ExitCode> {
    let text = presets::text(preset)
        .or_else(|| presets::campaign_text(preset))
        .ok_or_else(|| quadctl_sim::ConfigError::UnknownPreset(preset.to_string()))?;
    print!("{text}");
    Ok(ExitCode::SUCCESS)
}
