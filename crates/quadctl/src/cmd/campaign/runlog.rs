//! The run log of a campaign session: `runlog.csv` (finished runs, appended and synced as they
//! complete) and `runlog.json` (what it belongs to).

use super::*;

/// What a run log belongs to: `runlog.json` next to `runlog.csv`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub(super) struct LogMeta {
    /// The planned run indices `[first, end)` (a shard's slice).
    pub(super) range: [u64; 2],
    /// The engine name (`batch`, `scalar`, `batch-f32`, `scalar-f32`).
    pub(super) engine: String,
    /// Wall time of the sessions so far (s).
    #[serde(default)]
    pub(super) wall_seconds: f64,
    /// FNV-1a 64 of the campaign and base scenario the log's runs are drawn from
    /// ([`files_check`]); an older quadctl's log has none and is not checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) files_fnv1a64: Option<String>,
}

/// The check of a campaign's files: FNV-1a 64 of campaign.toml's text as quadctl writes it, of
/// the base scenario and, when the base flies a CSV trajectory, of that file (an input of every
/// run, read where base.toml names it), joined by 0x1F.
pub(super) fn files_check(
    cfg: &quadctl_sim::campaign::CampaignConfig,
    base: Option<&str>,
) -> String {
    let mut text = format!(
        "{}\u{1f}{}",
        crate::common::toml_text(cfg),
        base.unwrap_or("")
    );
    if let Some(csv) = base.and_then(csv_of) {
        // Unreadable: an empty text, which differs from what was read when the log began.
        let bytes = quadctl_sim::text::read_bounded(&csv, quadctl_sim::trajectory::MAX_CSV_BYTES)
            .unwrap_or_default();
        text.push('\u{1f}');
        text.push_str(&campaign_outputs::fnv1a64(bytes.as_bytes()));
    }
    campaign_outputs::fnv1a64(text.as_bytes())
}

/// The CSV trajectory the base scenario text `base` flies, if any.
pub(super) fn csv_of(base: &str) -> Option<PathBuf> {
    match quadctl_sim::Scenario::from_toml_with(base, &[])
        .ok()?
        .reference
        .trajectory
    {
        Some(quadctl_sim::trajectory::TrajectoryRef::Csv { path, .. }) => Some(PathBuf::from(path)),
        _ => None,
    }
}

pub(super) const LOG: &str = "runlog.csv";
pub(super) const LOG_META: &str = "runlog.json";

/// Reads `DIR/runlog.json`, when there is one.
pub(super) fn read_meta(dir: &Path) -> Result<Option<LogMeta>> {
    let p = dir.join(LOG_META);
    match super::read_own(&p) {
        Ok(t) => {
            Ok(Some(serde_json::from_str(&t).with_context(|| {
                format!("`{}` is damaged", p.display())
            })?))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(e).with_context(|| format!("cannot read `{}`", p.display())),
    }
}

pub(super) fn write_meta(dir: &Path, m: &LogMeta) -> Result<()> {
    let text = serde_json::to_string_pretty(m).expect("json") + "\n";
    output::atomic_write_bytes(&dir.join(LOG_META), text.as_bytes())?;
    Ok(())
}

/// The run log: finished chunks appended as they complete, synced to disk at most every second
/// (and at the end), so that a killed campaign loses at most its runs in flight (and, on a power
/// loss, its last second).
pub(super) struct RunLog {
    file: std::fs::File,
    pub(super) path: PathBuf,
    /// The columns (from the header), once known.
    names: Option<Vec<String>>,
    /// Rows end with their check (every log this version starts; not one of an older quadctl's
    /// logs, which it continues as they are).
    checked: bool,
    synced: Instant,
}

impl RunLog {
    /// Opens `DIR/runlog.csv`, keeping its complete rows (returned) and cutting a partial last
    /// row.
    pub(super) fn open(dir: &Path) -> Result<(Self, campaign_outputs::Table)> {
        use std::io::Seek;
        let path = dir.join(LOG);
        let read = campaign_outputs::Table::read_run_log(&path)?;
        let (table, valid) = (read.table, read.valid);
        let mut file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .with_context(|| format!("cannot open the run log `{}`", path.display()))?;
        file.set_len(valid)
            .and_then(|_| file.seek(std::io::SeekFrom::End(0)).map(|_| ()))
            .with_context(|| format!("cannot write the run log `{}`", path.display()))?;
        let names = (valid > 0).then(|| table.names.clone());
        Ok((
            Self {
                file,
                path,
                names,
                checked: read.checked || valid == 0,
                synced: Instant::now(),
            },
            table,
        ))
    }

    pub(super) fn append(&mut self, rows: &[quadctl_sim::campaign::RunRow]) -> Result<(), String> {
        use std::io::Write;
        let t = campaign_outputs::Table::from_rows(rows);
        let header = match &self.names {
            None => {
                self.names = Some(t.names.clone());
                true
            }
            Some(n) if *n == t.names => false,
            Some(_) => {
                return Err(format!(
                    "the run log `{}` has other columns than this campaign's runs",
                    self.path.display()
                ));
            }
        };
        self.file
            .write_all(&if self.checked {
                t.log_bytes(header)
            } else {
                t.csv_bytes(header)
            })
            .map_err(|e| format!("cannot append to `{}`: {e}", self.path.display()))?;
        if self.synced.elapsed().as_secs_f64() >= 1.0 {
            self.sync()?;
        }
        Ok(())
    }

    pub(super) fn sync(&mut self) -> Result<(), String> {
        self.synced = Instant::now();
        self.file
            .sync_data()
            .map_err(|e| format!("cannot sync `{}`: {e}", self.path.display()))
    }
}

/// The index ranges of `planned` that `done` (sorted by run) has no row for.
pub(super) fn todo_ranges(
    done: &campaign_outputs::Table,
    planned: std::ops::Range<u64>,
) -> Vec<std::ops::Range<u64>> {
    campaign_outputs::missing_ranges(done, planned)
        .into_iter()
        .map(|[a, b]| a..b)
        .collect()
}
