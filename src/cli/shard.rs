//! `--shard I/N`, `--shard auto` and `--shard auto/N`: which part of a batch
//! this process runs.
//!
//! A shard is a 0-based index `i` and a count `n`; the job at position `k`
//! of the expanded job list (file order, sweeps expanded) belongs to shard
//! `k mod n`. So the shards of one count partition the list exactly (every
//! job in exactly one shard, whatever `n`, including `n` larger than the
//! list: those shards are empty), and the partition depends only on the job
//! file: it is stable between runs, and appending jobs at the end never
//! moves an existing job to another shard.
//!
//! `auto` reads the index and count from the scheduler that started the
//! process, from exactly one of:
//!
//! | scheduler | index | count |
//! |---|---|---|
//! | Slurm job array | `SLURM_ARRAY_TASK_ID` − `SLURM_ARRAY_TASK_MIN` (÷ `SLURM_ARRAY_TASK_STEP`) | `SLURM_ARRAY_TASK_COUNT` |
//! | Kubernetes indexed Job | `JOB_COMPLETION_INDEX` (0-based) | `auto/N` or `FUTURIST_SHARD_COUNT` |
//! | GNU parallel | `PARALLEL_SEQ` − 1 (`{#}` is 1-based) | `auto/N`, `FUTURIST_SHARD_COUNT` or `PARALLEL_JOBSLOTS` |
//!
//! A count given as `auto/N` or `FUTURIST_SHARD_COUNT` must agree with
//! Slurm's own. GNU parallel exports `PARALLEL_SEQ` but not the number of
//! inputs (version 20221122, Debian 12's, exports no `PARALLEL_JOBSLOTS`
//! either; it is read, when some wrapper sets it, only if no count is
//! given): give the count, `parallel -j2 -n0 futurist batch F --shard auto/4
//! ::: 1 2 3 4` (`-n0`: the inputs only number the shards). Limits, each refused with the
//! variables and values named: an array that is not an evenly stepped range
//! (`--array=1,3,8`), an index at or past the count, variables of more than
//! one scheduler at once, a value that is not a whole number.

use anyhow::{Result, bail};

/// Where a shard came from, for the summary line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Shard {
    /// 0-based index.
    pub index: usize,
    /// Number of shards (>= 1).
    pub count: usize,
    /// What set it: `--shard 2/4`, `Slurm (SLURM_ARRAY_TASK_ID=5, …)`, ….
    pub source: String,
}

impl Shard {
    /// The whole batch.
    pub fn all() -> Self {
        Self {
            index: 0,
            count: 1,
            source: "no --shard".into(),
        }
    }

    /// True when the job at `position` of the expanded list is this shard's.
    pub fn owns(&self, position: usize) -> bool {
        position % self.count == self.index
    }
}

/// The environment variable that gives the shard count where the scheduler
/// does not (a Kubernetes indexed Job, GNU parallel).
pub const COUNT_VAR: &str = "FUTURIST_SHARD_COUNT";

const SLURM: [&str; 3] = [
    "SLURM_ARRAY_TASK_ID",
    "SLURM_ARRAY_TASK_MIN",
    "SLURM_ARRAY_TASK_COUNT",
];
const K8S: &str = "JOB_COMPLETION_INDEX";
const PARALLEL: [&str; 2] = ["PARALLEL_SEQ", "PARALLEL_JOBSLOTS"];

/// Parses `--shard` (`I/N` 1-based, `auto` or `auto/N`), reading the
/// scheduler's variables through `env` (the process environment in
/// [`from_env`]; a map in tests).
pub fn parse(spec: &str, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard> {
    let spec = spec.trim();
    let (head, tail) = match spec.split_once('/') {
        Some((h, t)) => (h.trim(), Some(t.trim())),
        None => (spec, None),
    };
    let whole = |s: &str, what: &str| -> Result<usize> {
        match s.parse::<usize>() {
            Ok(v) => Ok(v),
            Err(_) => bail!("--shard {spec}: {what} '{s}' is not a whole number"),
        }
    };
    if head == "auto" {
        let count = tail.map(|t| whole(t, "N")).transpose()?;
        if count == Some(0) {
            bail!("--shard {spec}: N must be at least 1");
        }
        return auto(spec, count, env);
    }
    let Some(tail) = tail else {
        bail!("--shard takes I/N (1-based, e.g. 2/8), auto or auto/N; got '{spec}'");
    };
    let (i, n) = (whole(head, "I")?, whole(tail, "N")?);
    if n == 0 || i == 0 || i > n {
        bail!("--shard {spec}: need 1 <= I <= N");
    }
    Ok(Shard {
        index: i - 1,
        count: n,
        source: format!("--shard {i}/{n}"),
    })
}

/// [`parse`] with the process environment.
pub fn from_env(spec: &str) -> Result<Shard> {
    parse(spec, &|k| std::env::var(k).ok())
}

/// `--shard auto[/N]`.
fn auto(spec: &str, given: Option<usize>, env: &dyn Fn(&str) -> Option<String>) -> Result<Shard> {
    let vars = Vars { spec, given, env };
    let user = vars.user_count()?;
    vars.one_scheduler()?;
    let (index, count, source) = if let Some(id) = vars.num(SLURM[0])? {
        let (index, count, source) = slurm(spec, id, &|k| vars.num(k))?;
        if let Some(n) = user.filter(|&n| n != count) {
            bail!(
                "--shard {spec}: {} but the Slurm array has {count} tasks (SLURM_ARRAY_TASK_COUNT={count})",
                vars.user_text(n)
            );
        }
        (index, count, source)
    } else if let Some(index) = vars.num(K8S)? {
        let Some(count) = user else {
            bail!(
                "--shard {spec}: {K8S}={index} gives the index but not the count: use --shard auto/N (N = the Job's completions) or set {COUNT_VAR}"
            );
        };
        (
            index,
            count,
            format!("{K8S}={index}, {}", vars.user_text(count)),
        )
    } else if let Some(seq) = vars.num(PARALLEL[0])? {
        vars.parallel(seq, user)?
    } else {
        bail!(
            "--shard {spec}: no scheduler variables are set: expected Slurm's SLURM_ARRAY_TASK_ID (with SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT), a Kubernetes indexed Job's JOB_COMPLETION_INDEX, or GNU parallel's PARALLEL_SEQ; or give --shard I/N"
        );
    };
    if index >= count {
        bail!(
            "--shard {spec}: index {index} (0-based, from {source}) is not below the count {count}"
        );
    }
    Ok(Shard {
        index,
        count,
        source,
    })
}

/// What `--shard SPEC` (`auto` or `auto/N`) reads from the environment.
struct Vars<'a> {
    spec: &'a str,
    /// The N of `auto/N`.
    given: Option<usize>,
    env: &'a dyn Fn(&str) -> Option<String>,
}

impl Vars<'_> {
    /// Variable `k`, trimmed, when set and not empty.
    fn get(&self, k: &str) -> Option<String> {
        (self.env)(k)
            .map(|v| v.trim().to_string())
            .filter(|v| !v.is_empty())
    }

    /// Variable `k` as a whole number, when set.
    fn num(&self, k: &str) -> Result<Option<usize>> {
        match self.get(k) {
            None => Ok(None),
            Some(v) => match v.parse::<usize>() {
                Ok(n) => Ok(Some(n)),
                Err(_) => bail!("--shard {}: {k}={v} is not a whole number", self.spec),
            },
        }
    }

    /// A count from the user: auto/N, or FUTURIST_SHARD_COUNT; both must
    /// agree.
    fn user_count(&self) -> Result<Option<usize>> {
        let spec = self.spec;
        let from_var = self.num(COUNT_VAR)?;
        if from_var == Some(0) {
            bail!("--shard {spec}: {COUNT_VAR}=0; the count must be at least 1");
        }
        Ok(match (self.given, from_var) {
            (Some(a), Some(b)) if a != b => {
                bail!("--shard {spec} says {a} shards but {COUNT_VAR}={b}")
            }
            (a, b) => a.or(b),
        })
    }

    /// Where the user's count `n` came from, as the user wrote it.
    fn user_text(&self, n: usize) -> String {
        if self.given.is_some() {
            format!("--shard auto/{n}")
        } else {
            format!("{COUNT_VAR}={n}")
        }
    }

    /// Refuses the variables of more than one scheduler.
    fn one_scheduler(&self) -> Result<()> {
        let present: Vec<&str> = [
            self.get(SLURM[0]).map(|_| "Slurm (SLURM_ARRAY_TASK_ID)"),
            self.get(K8S).map(|_| "Kubernetes (JOB_COMPLETION_INDEX)"),
            self.get(PARALLEL[0]).map(|_| "GNU parallel (PARALLEL_SEQ)"),
        ]
        .into_iter()
        .flatten()
        .collect();
        if present.len() > 1 {
            bail!(
                "--shard {}: variables of more than one scheduler are set ({}); give --shard I/N",
                self.spec,
                present.join(", ")
            );
        }
        Ok(())
    }

    /// GNU parallel's job `seq` (1-based): (index, count, source), the count
    /// the user's or the job slots.
    fn parallel(&self, seq: usize, user: Option<usize>) -> Result<(usize, usize, String)> {
        let spec = self.spec;
        if seq == 0 {
            bail!("--shard {spec}: PARALLEL_SEQ=0, but GNU parallel counts jobs from 1");
        }
        let (count, what) = match (user, self.num(PARALLEL[1])?) {
            (Some(n), _) => (n, self.user_text(n)),
            (None, Some(slots)) => (slots, format!("PARALLEL_JOBSLOTS={slots}")),
            (None, None) => bail!(
                "--shard {spec}: PARALLEL_SEQ={seq} gives the index but not the count: use --shard auto/N or set {COUNT_VAR} (or PARALLEL_JOBSLOTS)"
            ),
        };
        if count == 0 {
            bail!("--shard {spec}: {what}; the count must be at least 1");
        }
        if seq > count {
            bail!(
                "--shard {spec}: PARALLEL_SEQ={seq} is past {what}: give parallel as many inputs as shards (parallel -jJ -n0 futurist batch FILE --shard auto/N ::: 1 .. N)"
            );
        }
        Ok((seq - 1, count, format!("PARALLEL_SEQ={seq}, {what}")))
    }
}

/// A Slurm array task: (index, count, source). The array must be an evenly
/// stepped range (`--array=0-15`, `--array=1-31:2`); lists are refused.
fn slurm(
    spec: &str,
    id: usize,
    num: &dyn Fn(&str) -> Result<Option<usize>>,
) -> Result<(usize, usize, String)> {
    let (Some(min), Some(count)) = (num(SLURM[1])?, num(SLURM[2])?) else {
        bail!(
            "--shard {spec}: SLURM_ARRAY_TASK_ID={id} is set but not SLURM_ARRAY_TASK_MIN and SLURM_ARRAY_TASK_COUNT (is this an array job? sbatch --array=0-N)"
        );
    };
    if count == 0 {
        bail!("--shard {spec}: SLURM_ARRAY_TASK_COUNT=0");
    }
    if id < min {
        bail!("--shard {spec}: SLURM_ARRAY_TASK_ID={id} is below SLURM_ARRAY_TASK_MIN={min}");
    }
    let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1).max(1);
    let max = num("SLURM_ARRAY_TASK_MAX")?;
    let span = max.map(|m| m.saturating_sub(min));
    if let Some(span) = span
        && span != step * (count - 1)
    {
        bail!(
            "--shard {spec}: the Slurm array is not an evenly stepped range (SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_MAX={}, SLURM_ARRAY_TASK_STEP={step}, SLURM_ARRAY_TASK_COUNT={count}): use --array=0-{} or --shard I/N",
            min + span,
            count - 1
        );
    }
    if !(id - min).is_multiple_of(step) {
        bail!(
            "--shard {spec}: SLURM_ARRAY_TASK_ID={id} is not on the array's step (SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_STEP={step})"
        );
    }
    let index = (id - min) / step;
    Ok((
        index,
        count,
        format!(
            "SLURM_ARRAY_TASK_ID={id}, SLURM_ARRAY_TASK_MIN={min}, SLURM_ARRAY_TASK_COUNT={count}"
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(vars: &[(&str, &str)], spec: &str) -> Result<Shard> {
        let map: std::collections::HashMap<String, String> = vars
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        parse(spec, &|k| map.get(k).cloned())
    }

    #[test]
    fn explicit_and_every_scheduler() {
        let s = with(&[], "2/4").unwrap();
        assert_eq!((s.index, s.count), (1, 4));
        let s = with(
            &[
                ("SLURM_ARRAY_TASK_ID", "7"),
                ("SLURM_ARRAY_TASK_MIN", "5"),
                ("SLURM_ARRAY_TASK_MAX", "8"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
            "auto",
        )
        .unwrap();
        assert_eq!((s.index, s.count), (2, 4));
        let s = with(
            &[
                ("SLURM_ARRAY_TASK_ID", "5"),
                ("SLURM_ARRAY_TASK_MIN", "1"),
                ("SLURM_ARRAY_TASK_MAX", "7"),
                ("SLURM_ARRAY_TASK_STEP", "2"),
                ("SLURM_ARRAY_TASK_COUNT", "4"),
            ],
            "auto/4",
        )
        .unwrap();
        assert_eq!((s.index, s.count), (2, 4));
        let s = with(&[("JOB_COMPLETION_INDEX", "0")], "auto/3").unwrap();
        assert_eq!((s.index, s.count), (0, 3));
        let s = with(
            &[("JOB_COMPLETION_INDEX", "2"), ("FUTURIST_SHARD_COUNT", "3")],
            "auto",
        )
        .unwrap();
        assert_eq!((s.index, s.count), (2, 3));
        let s = with(&[("PARALLEL_SEQ", "3"), ("PARALLEL_JOBSLOTS", "4")], "auto").unwrap();
        assert_eq!((s.index, s.count), (2, 4));
        let s = with(
            &[("PARALLEL_SEQ", "6"), ("PARALLEL_JOBSLOTS", "2")],
            "auto/8",
        )
        .unwrap();
        assert_eq!((s.index, s.count), (5, 8));
    }

    #[test]
    fn refusals_name_the_variables() {
        let e = |vars: &[(&str, &str)], spec: &str| with(vars, spec).unwrap_err().to_string();
        let none = e(&[], "auto");
        for v in [
            "SLURM_ARRAY_TASK_ID",
            "JOB_COMPLETION_INDEX",
            "PARALLEL_SEQ",
        ] {
            assert!(none.contains(v), "{none}");
        }
        assert!(e(&[("JOB_COMPLETION_INDEX", "1")], "auto").contains("FUTURIST_SHARD_COUNT"));
        assert!(e(&[("JOB_COMPLETION_INDEX", "3")], "auto/3").contains("not below"));
        assert!(
            e(
                &[("JOB_COMPLETION_INDEX", "1"), ("FUTURIST_SHARD_COUNT", "4")],
                "auto/3"
            )
            .contains("FUTURIST_SHARD_COUNT=4")
        );
        let slurm = [
            ("SLURM_ARRAY_TASK_ID", "1"),
            ("SLURM_ARRAY_TASK_MIN", "0"),
            ("SLURM_ARRAY_TASK_COUNT", "4"),
        ];
        assert!(e(&slurm, "auto/5").contains("SLURM_ARRAY_TASK_COUNT=4"));
        assert!(e(&[("SLURM_ARRAY_TASK_ID", "1")], "auto").contains("SLURM_ARRAY_TASK_MIN"));
        let list = [
            ("SLURM_ARRAY_TASK_ID", "3"),
            ("SLURM_ARRAY_TASK_MIN", "1"),
            ("SLURM_ARRAY_TASK_MAX", "8"),
            ("SLURM_ARRAY_TASK_COUNT", "3"),
        ];
        assert!(e(&list, "auto").contains("evenly stepped"));
        assert!(
            e(
                &[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_MIN", "0")],
                "auto"
            )
            .contains("SLURM_ARRAY_TASK_ID=x")
        );
        let both = e(
            &[slurm[0], slurm[1], slurm[2], ("PARALLEL_SEQ", "1")],
            "auto",
        );
        assert!(both.contains("more than one"), "{both}");
        assert!(e(&[("PARALLEL_SEQ", "5"), ("PARALLEL_JOBSLOTS", "4")], "auto").contains("past"));
        assert!(e(&[("PARALLEL_SEQ", "1")], "auto").contains("PARALLEL_JOBSLOTS"));
        assert!(e(&[], "auto/0").contains("at least 1"));
        assert!(e(&[], "0/3").contains("1 <= I <= N"));
        assert!(e(&[], "3").contains("I/N"));
    }

    #[test]
    fn shards_partition_exactly() {
        for n in 1..=7 {
            let mut seen = [0; 20];
            for i in 0..n {
                let s = Shard {
                    index: i,
                    count: n,
                    source: String::new(),
                };
                for (k, c) in seen.iter_mut().enumerate() {
                    if s.owns(k) {
                        *c += 1;
                    }
                }
            }
            assert!(seen.iter().all(|&c| c == 1));
        }
    }
}
