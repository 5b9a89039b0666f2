//! `quadctl presets` and `quadctl show`: the embedded scenarios and campaigns.

use std::process::ExitCode;

use anyhow::Result;
use quadctl_sim::config::Scenario;
use quadctl_sim::presets;

/// `quadctl presets`: every embedded scenario and campaign, with its description.
pub(crate) fn presets_cmd() -> Result<ExitCode> {
    if crate::ui::ui().json {
        let mut scenarios = Vec::new();
        for (name, text) in presets::PRESETS {
            let sc = Scenario::from_toml(text)?;
            scenarios.push(serde_json::json!({"name": name, "description": sc.description}));
        }
        let mut vehicles = Vec::new();
        for (name, text) in quadctl_sim::vehicle::VEHICLES {
            let v = quadctl_sim::vehicle::VehicleConfig::from_toml(text)?;
            vehicles.push(serde_json::json!({"name": name, "description": v.description}));
        }
        let mut campaigns = Vec::new();
        for (name, text) in presets::CAMPAIGNS {
            let c = quadctl_sim::campaign::CampaignConfig::from_toml(text)?;
            campaigns.push(
                serde_json::json!({"name": name, "runs": c.runs, "description": c.description}),
            );
        }
        crate::ui::print_json(&serde_json::json!({
            "scenarios": scenarios,
            "vehicles": vehicles,
            "campaigns": campaigns,
            "controllers": quadctl_sim::compare::controllers(),
        }));
        return Ok(ExitCode::SUCCESS);
    }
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
    println!(
        "controllers (compare --controllers; quadctl show controller:KIND shows the default gains):\n  {}",
        quadctl_sim::compare::controllers().join(", ")
    );
    Ok(ExitCode::SUCCESS)
}

/// The `[controller]` table controller `name` flies with by default on the paper's vehicle
/// (`xian2015`; the full-pose laws on `hover-gust`, a trajectory of the same vehicle): what
/// `quadctl compare` gives it.
fn controller_defaults(name: &str) -> Result<String> {
    use anyhow::Context;
    let names = quadctl_sim::compare::controllers();
    if !names.iter().any(|n| n == name) {
        anyhow::bail!(
            "unknown controller `{name}` (one of: {}){}",
            names.join(", "),
            crate::common::did_you_mean(name, names.iter().map(String::as_str))
        );
    }
    let mut last = None;
    for base in ["xian2015", "hover-gust"] {
        let sc = presets::load(base, &[])?;
        match quadctl_sim::compare::with_controller(&sc, name) {
            Ok(sc) => {
                #[derive(serde::Serialize)]
                struct Only<'a> {
                    controller: &'a quadctl_sim::config::ControllerConfig,
                }
                let t = toml::to_string(&Only {
                    controller: &sc.controller,
                })
                .context("the controller table serialises")?;
                return Ok(format!(
                    "# {name}: the default gains `quadctl compare` flies on `{base}` ({} kg); placed for another vehicle with --vehicle\n{t}",
                    sc.plant.mass_kg
                ));
            }
            Err(e) => last = Some(e),
        }
    }
    Err(last.expect("tried a base").into())
}

/// `quadctl show PRESET`: the preset's TOML as embedded; `quadctl show vehicle:NAME`: a
/// vehicle's file and what follows from it (the plant's keys, the rotor limits, T/W).
pub(crate) fn show_cmd(preset: &str) -> Result<ExitCode> {
    // `vehicle:NAME`; a bare name is a scenario or campaign first (`xian2015` is both a
    // scenario and a vehicle: `quadctl show xian2015` stays the scenario).
    // `--json`: the TOML (without its comment lines) as JSON.
    let json_of = |text: &str| -> Result<serde_json::Value> {
        let v: toml::Value = toml::from_str(text)?;
        Ok(serde_json::to_value(v)?)
    };
    if preset == "controllers" {
        let mut all = serde_json::Map::new();
        for name in quadctl_sim::compare::controllers() {
            let t = controller_defaults(&name)?;
            if crate::ui::ui().json {
                all.insert(name, json_of(&t)?["controller"].clone());
            } else {
                println!("{t}");
            }
        }
        if crate::ui::ui().json {
            crate::ui::print_json(&serde_json::Value::Object(all));
        }
        return Ok(ExitCode::SUCCESS);
    }
    if let Some(name) = preset.strip_prefix("controller:") {
        let t = controller_defaults(name)?;
        if crate::ui::ui().json {
            crate::ui::print_json(&json_of(&t)?);
        } else {
            print!("{t}");
        }
        return Ok(ExitCode::SUCCESS);
    }
    let is_preset = presets::text(preset).is_some() || presets::campaign_text(preset).is_some();
    let vehicle = preset.strip_prefix("vehicle:").or_else(|| {
        (!is_preset && quadctl_sim::vehicle::vehicle_text(preset).is_some()).then_some(preset)
    });
    if let Some(name) = vehicle {
        let v = quadctl_sim::vehicle::builtin(name)?;
        let text = quadctl_sim::vehicle::vehicle_text(name).expect("a built-in");
        if crate::ui::ui().json {
            let g = 9.81;
            let mut j = json_of(text)?;
            j["derived"] = serde_json::json!({
                "arm_m": v.moment_arm_m(),
                "yaw_coeff_m": v.yaw_coeff(),
                "thrust_limits_n": v.thrust_limits_n(),
                "hover_thrust_per_rotor_n": v.mass_kg * g / 4.0,
                "thrust_to_weight": v.thrust_limits_n().map(|_| v.thrust_to_weight(g)),
            });
            crate::ui::print_json(&j);
            return Ok(ExitCode::SUCCESS);
        }
        print!("{text}");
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
    let Some(text) = presets::text(preset).or_else(|| presets::campaign_text(preset)) else {
        let names = presets::PRESETS
            .iter()
            .chain(presets::CAMPAIGNS)
            .map(|(n, _)| *n)
            .chain(quadctl_sim::vehicle::VEHICLES.iter().map(|(n, _)| *n))
            .chain(["controllers"]);
        anyhow::bail!(
            "{}{}",
            quadctl_sim::ConfigError::UnknownPreset(preset.to_string()),
            crate::common::did_you_mean(preset, names)
        );
    };
    if crate::ui::ui().json {
        crate::ui::print_json(&json_of(text)?);
        return Ok(ExitCode::SUCCESS);
    }
    print!("{text}");
    Ok(ExitCode::SUCCESS)
}
