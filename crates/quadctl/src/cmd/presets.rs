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
    println!("vehicles (--vehicle NAME; quadctl show vehicle:NAME):");
    for (name, text) in quadctl_sim::vehicle::VEHICLES {
        let v = quadctl_sim::vehicle::VehicleConfig::from_toml(text)?;
        println!("  {name:<20} {}", v.description);
    }
    println!("campaigns (quadctl campaign):");
    for (name, text) in presets::CAMPAIGNS {
        let c = quadctl_sim::campaign::CampaignConfig::from_toml(text)?;
        println!("  {name:<20} {} runs: {}", c.runs, c.description);
    }
    Ok(ExitCode::SUCCESS)
}

/// `quadctl show PRESET`: the preset's TOML as embedded; `quadctl show vehicle:NAME`: a
/// vehicle's file and what follows from it (the plant's keys, the rotor limits, T/W).
pub(crate) fn show_cmd(preset: &str) -> Result<ExitCode> {
    // `vehicle:NAME`; a bare name is a scenario or campaign first (`xian2015` is both a
    // scenario and a vehicle: `quadctl show xian2015` stays the scenario).
    let is_preset = presets::text(preset).is_some() || presets::campaign_text(preset).is_some();
    let vehicle = preset.strip_prefix("vehicle:").or_else(|| {
        (!is_preset && quadctl_sim::vehicle::vehicle_text(preset).is_some()).then_some(preset)
    });
    if let Some(name) = vehicle {
        let v = quadctl_sim::vehicle::builtin(name)?;
        print!(
            "{}",
            quadctl_sim::vehicle::vehicle_text(name).expect("a built-in")
        );
        let g = 9.81;
        println!("\n# Derived (what the plant, mixer and actuators get):");
        println!(
            "#   plant.arm_m = {} m (moment arm of (94)), plant.yaw_coeff_m = {:.6} m, plant.rotor_layout = {:?}",
            v.moment_arm_m(),
            v.yaw_coeff(),
            v.rotor_layout()
        );
        match v.thrust_limits_n() {
            Some([lo, hi]) => println!(
                "#   actuators.thrust_limits_n = [{lo}, {hi:.6}] N per rotor; hover {:.6} N per rotor; thrust/weight {:.2}; roll authority about hover {:.3e} N·m",
                v.mass_kg * g / 4.0,
                v.thrust_to_weight(g),
                v.roll_authority_nm(g)
            ),
            None => println!("#   actuators.thrust_limits_n: none (ideal rotors)"),
        }
        println!(
            "#   actuators.motor_time_constant_s = {} s",
            v.motor_time_constant_s
        );
        return Ok(ExitCode::SUCCESS);
    }
    let text = presets::text(preset)
        .or_else(|| presets::campaign_text(preset))
        .ok_or_else(|| quadctl_sim::ConfigError::UnknownPreset(preset.to_string()))?;
    print!("{text}");
    Ok(ExitCode::SUCCESS)
}
