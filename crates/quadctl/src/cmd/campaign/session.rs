//! A campaign session: the runs of a campaign (or shard) not yet in its run log, stopped
//! gracefully by signals, and the outputs written from the log.

use super::*;

use super::runlog::*;

/// Set by the first SIGINT, SIGTERM or SIGHUP: start no new run, finish those in flight.
static STOP: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
/// Set by a second signal: drop the runs in flight, write the outputs of the runs done, exit.
static ABORT: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
static SIGNALS: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);

/// A progress bar of `planned` runs on a terminal, none otherwise (or with `--quiet`).
fn progress_bar(planned: u64) -> Option<indicatif::ProgressBar> {
    let b = crate::ui::bar(planned, "{bar:40} {pos}/{len} runs, {msg}, ETA {eta}")?;
    b.set_message("0 not tracked");
    Some(b)
}

/// The worker threads for `--threads`: at most the cores (the note of a cap is `main`'s).
fn worker_threads(asked: Option<usize>) -> usize {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    match asked {
        None | Some(0) => cores,
        Some(t) => t.min(cores),
    }
}

/// Everything a campaign session needs to write its outputs from its run log.
struct Finish<'a> {
    out: &'a Path,
    cfg: &'a quadctl_sim::campaign::CampaignConfig,
    range: std::ops::Range<u64>,
    meta: LogMeta,
    start: Instant,
    threads: usize,
    shard: Option<&'a str>,
}

impl Finish<'_> {
    /// Writes runs.csv, runs.parquet, summary.json, figures and the report from the run log;
    /// returns the exit code.
    fn write(&self, log: &mut RunLog, stopped: bool) -> Result<ExitCode> {
        log.sync().map_err(anyhow::Error::msg)?;
        let (table, _) = campaign_outputs::Table::read_log(&log.path)?;
        let table = table.sorted_unique();
        let planned = self.range.end - self.range.start;
        let done = (table.len() as u64).min(planned);
        let interrupted = done < planned;
        let mut meta = self.meta.clone();
        meta.wall_seconds += self.start.elapsed().as_secs_f64();
        write_meta(self.out, &meta)?;
        let mut summary = campaign_outputs::summarise_planned(
            &table,
            self.cfg,
            self.range.clone(),
            interrupted,
            meta.wall_seconds,
        );
        summary.engine = meta.engine.clone();
        campaign_outputs::write(self.out, &table, &summary).with_context(|| {
            // The run log is complete and synced: nothing flown is lost.
            format!(
                "cannot write the campaign's outputs (its run log keeps every run flown: `quadctl campaign --resume {}` writes them once the cause is mended)",
                self.out.display()
            )
        })?;
        list_written(self.out);
        if crate::ui::ui().json {
            crate::ui::print_json_file(&self.out.join("summary.json"))?;
        }
        crate::say!(
            "{}: {} runs{} ({}) on {} thread{} in {:.2} s — {}{}; {:.3e} drone-steps/s ({} engine); outputs in {}",
            self.cfg.name,
            table.len(),
            if interrupted {
                format!(
                    " (interrupted{}: `quadctl campaign --resume {}` continues)",
                    if stopped { " by a signal" } else { "" },
                    self.out.display()
                )
            } else {
                String::new()
            },
            // A resumed shard has no --shard: its range says it.
            match self.shard {
                Some(s) => format!("shard {s}, runs {}..{}", self.range.start, self.range.end),
                None if self.range == (0..self.cfg.runs) => "all".to_string(),
                None => format!("runs {}..{}", self.range.start, self.range.end),
            },
            self.threads,
            if self.threads == 1 { "" } else { "s" },
            meta.wall_seconds,
            summary.rates_line(),
            if interrupted {
                format!("; statistics over {}", summary.statistics_label())
            } else {
                String::new()
            },
            summary.drone_steps_per_second,
            summary.engine,
            self.out.display()
        );
        // A signal is said by the status, also when every run had started before it (then the
        // outputs are complete).
        if interrupted && !stopped {
            // Every run was flown, and yet some are not in the log: not a signal's exit code.
            bail!(
                "the run log `{}` holds {done} of the {planned} runs flown (was it edited while the campaign ran?): the outputs are those of the runs it holds; `quadctl campaign --resume {}` flies the others",
                log.path.display(),
                self.out.display()
            );
        }
        Ok(if stopped {
            ExitCode::from(crate::signals::stopped_code())
        } else {
            ExitCode::SUCCESS
        })
    }
}

/// What a campaign session runs: its output directory, the campaign, its base scenario text and
/// the run indices of this shard.
struct Target {
    out: PathBuf,
    cfg: quadctl_sim::campaign::CampaignConfig,
    base_text: String,
    range: std::ops::Range<u64>,
    /// The output's lock, held for the whole session: one writer per run log.
    _lock: crate::outlock::OutLock,
}

impl Target {
    /// The target of `--resume DIR`: the campaign stored there (a campaign or `--runs` given as
    /// well must be the same).
    fn resumed(a: &CampaignArgs, dir: &Path) -> Result<Target> {
        if !dir.is_dir() {
            bail!(
                "--resume `{}`: no such directory, so nothing to resume (start the campaign with `quadctl campaign CAMPAIGN --out {}`)",
                dir.display(),
                dir.display()
            );
        }
        if let Some(s) = &a.shard {
            bail!(
                "--resume {} continues the shard stored there: leave out --shard {s}",
                dir.display()
            );
        }
        if let Some(o) = &a.out
            && !same_dir(o, dir)
        {
            bail!(
                "--resume {} writes into that directory: leave out --out, or give the same one",
                dir.display()
            );
        }
        let lock = crate::outlock::OutLock::take(&crate::outdir::resolve(dir))?;
        let (cfg, base) = stored_campaign(dir)?;
        // A campaign killed (SIGKILL) while it wrote its first files has its campaign.toml and
        // no run log: no run was flown, and the shard it was is not recorded.
        let meta = read_meta(dir)?.ok_or_else(|| {
            anyhow::anyhow!(
                "`{}` has no run log ({LOG_META}): its campaign was stopped before its first run, so there is nothing to resume; run the same command again (`quadctl campaign CAMPAIGN --out {} [--shard K/N]`), which starts it there",
                dir.display(),
                dir.display()
            )
        })?;
        let base = base.ok_or_else(|| anyhow::anyhow!("`{}` has no base.toml", dir.display()))?;
        if let Some(spec) = &a.campaign {
            let (c, b) = load_campaign(spec, a.runs)?;
            if c != cfg || b != base {
                bail!(
                    "`{}` holds another campaign than `{spec}` (campaign.toml or base.toml differ)",
                    dir.display()
                );
            }
        }
        if a.runs.is_some_and(|r| r != cfg.runs) {
            bail!(
                "--runs differs from the campaign in `{}` ({} runs)",
                dir.display(),
                cfg.runs
            );
        }
        quadctl_sim::campaign::check_table_memory(meta.range[1].saturating_sub(meta.range[0]))?;
        // What `fresh` wrote: a non-empty slice of the campaign's runs (an edited or damaged
        // file would resume an empty shard, or runs the campaign does not have).
        let [lo, hi] = meta.range;
        if !(lo < hi && hi <= cfg.runs) {
            bail!(
                "`{}` is damaged: its range {lo}..{hi} is not a shard of campaign `{}` ({} runs); restore it, or run the campaign again into another --out",
                dir.join(LOG_META).display(),
                cfg.name,
                cfg.runs
            );
        }
        Ok(Target {
            out: dir.to_path_buf(),
            cfg,
            base_text: base,
            range: meta.range[0]..meta.range[1],
            _lock: lock,
        })
    }

    /// The target of the command line: `--resume DIR`, or `CAMPAIGN --out DIR [--shard k/N]`.
    fn new(a: &CampaignArgs) -> Result<Target> {
        let t = match &a.resume {
            Some(dir) => Target::resumed(a, dir)?,
            None => Target::fresh(a)?,
        };
        if t.range.is_empty() {
            bail!(
                "shard {} of campaign `{}` has no runs: {} runs cannot fill that many shards (use at most {} shards)",
                a.shard.as_deref().unwrap_or("?"),
                t.cfg.name,
                t.cfg.runs,
                t.cfg.runs
            );
        }
        Ok(t)
    }

    /// The target of `quadctl campaign CAMPAIGN --out DIR [--shard k/N]`.
    fn fresh(a: &CampaignArgs) -> Result<Target> {
        let spec = a.campaign.clone().ok_or_else(|| {
            anyhow::anyhow!(
                "name a campaign file or preset ({}), --resume DIR, or use `campaign merge`",
                presets::CAMPAIGNS
                    .iter()
                    .map(|c| c.0)
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })?;
        let out = a
            .out
            .clone()
            .ok_or_else(|| anyhow::anyhow!("--out DIR is required"))?;
        let (cfg, base_text) = load_campaign(&spec, a.runs)?;
        // The campaign file and the files it names (its base scenario, its vehicle), as given
        // and beside the campaign file: none may be in --out, which `--force` empties.
        let beside = Path::new(&spec).parent().unwrap_or(Path::new("."));
        let named = std::iter::once(cfg.base.as_str()).chain(cfg.vehicle.as_deref());
        let mut files: Vec<PathBuf> = std::iter::once(PathBuf::from(&spec))
            .chain(named.flat_map(|n| [PathBuf::from(n), beside.join(n)]))
            .filter(|p| p.is_file())
            .collect();
        // And the base's CSV trajectory (base.toml holds its path absolute).
        if let Ok(b) = quadctl_sim::Scenario::from_toml_with(&base_text, &[])
            && let Some(quadctl_sim::trajectory::TrajectoryRef::Csv { path, .. }) =
                &b.reference.trajectory
        {
            files.push(PathBuf::from(path));
        }
        let spec_file: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
        crate::outdir::check_inputs(&out, &spec_file)?;
        let lock = crate::outlock::OutLock::take(&crate::outdir::resolve(&out))?;
        // A campaign writes into its directory as it goes (its run log is what `--resume`
        // continues): not into a directory quadctl did not write; `--force` starts afresh.
        crate::outdir::check_target(&out, crate::outdir::Writes::Into, "campaign")?;
        let range = match &a.shard {
            Some(s) => quadctl_sim::campaign::shard(s, cfg.runs)?,
            None => 0..cfg.runs,
        };
        // Everything that can be checked before anything is written (or removed by --force):
        // the base and every `[[param]]` key (misspelt, an index out of range, empty).
        let asked = engine(
            a.engine.unwrap_or(EngineArg::Batch),
            a.precision.unwrap_or(PrecisionArg::F64),
        );
        quadctl_sim::campaign::check_before_flying(
            &cfg,
            &base_text,
            range.clone(),
            asked,
            rayon::current_num_threads(),
        )
        .with_context(|| format!("campaign `{}`", cfg.name))?;
        if crate::ui::ui().force && out.exists() {
            std::fs::remove_dir_all(&out)
                .with_context(|| format!("cannot remove `{}` (--force)", out.display()))?;
        }
        Ok(Target {
            out,
            cfg,
            base_text,
            range,
            _lock: lock,
        })
    }

    /// The run log's metadata for this session: a new one, or the one in `out` when it belongs
    /// to the same campaign and shard. On a resume the engine may change (batch and scalar give
    /// the same bits), the precision not.
    fn log_meta(&self, a: &CampaignArgs) -> Result<LogMeta> {
        let asked = engine(
            a.engine.unwrap_or(EngineArg::Batch),
            a.precision.unwrap_or(PrecisionArg::F64),
        );
        let range = [self.range.start, self.range.end];
        let Some(p) = read_meta(&self.out)? else {
            return Ok(LogMeta {
                range,
                engine: asked.name().into(),
                wall_seconds: 0.0,
                files_fnv1a64: Some(files_check(&self.cfg, Some(&self.base_text))),
            });
        };
        let out = self.out.display();
        let (c, b) = stored_campaign(&self.out)?;
        // A log without a finished run (a campaign that failed at its first draw) holds
        // nothing to keep: another campaign starts afresh there.
        let finished = campaign_outputs::Table::read_log(&self.out.join(LOG))
            .map_or(true, |(t, _)| !t.is_empty());
        if !finished {
            return Ok(LogMeta {
                range,
                engine: asked.name().into(),
                wall_seconds: 0.0,
                files_fnv1a64: Some(files_check(&self.cfg, Some(&self.base_text))),
            });
        }
        if c != self.cfg || b.as_deref() != Some(self.base_text.as_str()) {
            bail!(
                "`{out}` holds another campaign's run log (campaign.toml or base.toml differ): choose another --out, or delete it"
            );
        }
        if p.range != range {
            bail!(
                "`{out}` holds the run log of runs {}..{}, not {}..{}: choose another --out (or the same --shard)",
                p.range[0],
                p.range[1],
                range[0],
                range[1]
            );
        }
        let stored = Engine::from_name(&p.engine).unwrap_or_default();
        if a.precision.is_none() && stored.is_f32() {
            // The default is f64: keeping the log's f32 rows deserves a word.
            // `--resume` takes no campaign file: afresh means the campaign again into --out.
            let afresh = if a.resume.is_some() {
                "the campaign with `--out` and `--force` flies it afresh in f64"
            } else {
                "`--force` flies the campaign afresh in f64"
            };
            crate::warn!(
                "`{out}` was flown in f32 (the {} engine): its runs continue and are kept in f32 ({afresh})",
                p.engine
            );
        }
        if a.precision.is_some() && asked.is_f32() != stored.is_f32() {
            let prec = |e: Engine| if e.is_f32() { "f32" } else { "f64" };
            bail!(
                "`{out}` was run in {} (the {} engine): resuming in {} would mix rows of two precisions (give --precision {}, or none)",
                prec(stored),
                p.engine,
                prec(asked),
                prec(stored)
            );
        }
        let lock_step = match a.engine {
            Some(e) => matches!(e, EngineArg::Batch),
            None => stored.lanes() > 1,
        };
        Ok(LogMeta {
            engine: Engine::new(lock_step, stored.is_f32()).name().into(),
            ..p
        })
    }
}

/// Installs the handler of SIGINT, SIGTERM and SIGHUP: the first sets [`STOP`], a second [`ABORT`].
fn on_signals() {
    use std::sync::atomic::Ordering;
    crate::signals::set_handler(|_| {
        if SIGNALS.fetch_add(1, Ordering::SeqCst) == 0 {
            STOP.store(true, Ordering::SeqCst);
            crate::status!(
                "stopping: finishing the runs in flight, then writing the outputs (signal again to stop at once)"
            );
        } else {
            ABORT.store(true, Ordering::SeqCst);
        }
    });
}

/// `quadctl campaign CAMPAIGN`: the runs of the campaign (or of one shard) and their outputs.
pub(super) fn run_campaign(a: CampaignArgs) -> Result<ExitCode> {
    use quadctl_sim::campaign;
    let t = Target::new(&a)?;
    // Before anything is written into --out: a signal from here on stops the campaign
    // gracefully (its files whole, a run log `--resume` continues), never half-made.
    on_signals();
    let stored = read_meta(&t.out)?;
    let mut meta = t.log_meta(&a)?;
    let engine = Engine::from_name(&meta.engine).unwrap_or_default();
    write_campaign_files(&t.out, &t.cfg, Some(&t.base_text))?;
    write_meta(&t.out, &meta)?;
    let (mut log, done) = RunLog::open(&t.out)?;
    let todo = todo_ranges(&done.sorted_unique(), t.range.clone());
    let planned = t.range.end - t.range.start;
    let already = planned - todo.iter().map(|r| r.end - r.start).sum::<u64>();
    // Nothing left to fly: the runs are the stored engine's, whatever --engine says now.
    let quiet = crate::ui::ui().quiet;
    if let Some(s) = stored.filter(|_| todo.is_empty())
        && s.engine != meta.engine
    {
        crate::note!(
            "every run of `{}` is already flown (the {} engine): --engine changes nothing",
            t.out.display(),
            s.engine
        );
        meta.engine = s.engine;
        write_meta(&t.out, &meta)?;
    }
    if already > 0 && !quiet {
        crate::status!(
            "resuming `{}`: {already} of {planned} runs already done",
            t.out.display()
        );
    }
    let threads = worker_threads(crate::ui::ui().threads);
    let bar = progress_bar(planned);
    if let Some(b) = &bar {
        b.set_position(already);
    }
    let finish = Finish {
        out: &t.out,
        cfg: &t.cfg,
        range: t.range.clone(),
        meta,
        start: Instant::now(),
        threads,
        shard: a.shard.as_deref(),
    };
    let (mut n, mut failed) = (already, 0u64);
    let mut kept_wall = Instant::now();
    // A marker for scripts and tests: the log is open, runs are starting (not with -q).
    if !quiet {
        crate::status!(
            "started: {} runs to do, run log {}",
            planned - already,
            t.out.join(LOG).display()
        );
    }
    let end = campaign::run_streaming(
        &t.cfg,
        &t.base_text,
        todo,
        engine,
        &campaign::Stream {
            stop: &STOP,
            abort: &ABORT,
            threads,
        },
        &mut |e| match e {
            campaign::Event::Rows(rows) => {
                log.append(&rows)?;
                // The wall time so far, kept every 2 s: a killed session's time counts in the
                // throughput a resume reports (its runs do: they are in the log).
                if kept_wall.elapsed() >= std::time::Duration::from_secs(2) {
                    kept_wall = Instant::now();
                    let mut m = finish.meta.clone();
                    m.wall_seconds += finish.start.elapsed().as_secs_f64();
                    write_meta(&t.out, &m).map_err(|e| format!("{e:#}"))?;
                }
                n += rows.len() as u64;
                failed += rows
                    .iter()
                    .filter(|r| r.outcome != campaign::Outcome::Tracked)
                    .count() as u64;
                if let Some(b) = &bar {
                    b.set_position(n);
                    b.set_message(format!("{failed} not tracked"));
                }
                Ok(())
            }
            campaign::Event::Abort => {
                // A second signal: the runs in flight are dropped; the outputs of the runs done
                // are written and the process ends now.
                if let Some(b) = &bar {
                    b.finish_and_clear();
                }
                crate::status!("stopping at once: the runs in flight are dropped");
                let code = match finish.write(&mut log, true) {
                    Ok(_) => i32::from(crate::signals::stopped_code()),
                    Err(e) => {
                        crate::status!("error: {e:#}");
                        1
                    }
                };
                crate::outlock::exit_now(code)
            }
        },
    );
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match end {
        Ok(end) => finish.write(
            &mut log,
            end != campaign::End::Complete || STOP.load(std::sync::atomic::Ordering::SeqCst),
        ),
        Err(e) => {
            // The runs done stay in the run log; a resume continues after a fix.
            let _ = log.sync();
            Err(e.into())
        }
    }
}
