//! The one batch runner: many flights on a bounded pool of worker threads, with per-job progress
//! and one cancel flag. Used by `vd-sim compare` / `run`, by the wheel (`vdrone.simulate_many`,
//! `vdrone.compare`) and by [`compare`].
//!
//! A [`Job`] is a config, a controller and optionally the path of its MCAP log (written while the
//! flight flies, [`crate::mcap_log::simulate_logged`]). [`run_batch`] returns one result per job,
//! in
//! input order: a failed job (an invalid config, a log that cannot be written) does not stop the
//! others.

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use rayon::prelude::*;

use crate::config::{RecordMode, SimConfig};
use crate::controller::ControllerKind;
use crate::error::{Result, SimError};
use crate::flight::{Flight, RunHooks, simulate};

/// One flight to run.
#[derive(Debug, Clone, PartialEq)]
pub struct Job {
    /// The configuration to fly.
    pub config: SimConfig,
    /// The controller.
    pub controller: ControllerKind,
    /// Where to write its MCAP log (encoding `config.run.log_encoding`), if anywhere.
    pub log: Option<PathBuf>,
}

impl Job {
    /// A job without a log.
    pub fn new(config: SimConfig, controller: ControllerKind) -> Self {
        Self {
            config,
            controller,
            log: None,
        }
    }

    /// The same job, logged to `path`.
    pub fn with_log(self, path: impl Into<PathBuf>) -> Self {
        Self {
            log: Some(path.into()),
            ..self
        }
    }

    /// Flies the job on the calling thread. A log needs samples: a job with a log and
    /// `run.record = "metrics"` is an error.
    pub fn run(&self, hooks: RunHooks<'_>) -> Result<Flight> {
        let (flight, logged) = self.run_logged(hooks)?;
        logged.map(|()| flight)
    }

    /// Flies the job on the calling thread, keeping the flight when only its log failed
    /// ([`crate::mcap_log::simulate_and_log`]); the second part is `Ok` for a job without a log.
    /// A config whose hover the pack cannot power fails before flying
    /// ([`SimConfig::check_hover`]).
    pub fn run_logged(&self, hooks: RunHooks<'_>) -> LoggedFlight {
        self.config.validate()?;
        self.config.check_hover()?;
        match &self.log {
            Some(_) if self.config.run.record == RecordMode::Metrics => {
                Err(SimError::invalid_config(
                    "run.record",
                    "metrics",
                    "\"full\" for a flight with an MCAP log (a metrics-only flight keeps no sample)",
                ))
            }
            Some(path) => crate::mcap_log::writer::simulate_and_log(
                &self.config,
                self.controller,
                hooks,
                path,
            ),
            None => simulate(&self.config, self.controller, hooks).map(|f| (f, Ok(()))),
        }
    }
}

/// A progress report of one job (called on the worker thread flying it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JobProgress {
    /// The job's index in the batch.
    pub index: usize,
    /// Its simulated time so far (s); at the end, the duration flown.
    pub time: f64,
    /// `true` for the job's last report (it ended, successfully or not).
    pub done: bool,
}

/// A progress callback.
pub type ProgressHook<'a> = &'a (dyn Fn(JobProgress) + Sync);

/// How a batch runs.
#[derive(Default, Clone, Copy)]
pub struct BatchOptions<'a> {
    /// Worker threads: `None` = rayon's global pool (one per core), `Some(n)` = a pool of
    /// `1 ≤ n ≤` [`MAX_WORKERS`] (no more threads than jobs are started).
    pub workers: Option<usize>,
    /// When set to `true`, every running flight ends `interrupted` (within 10 ms of simulated time,
    /// [`crate::flight::CANCEL_POLL_PERIOD`]) and the jobs not started yet are flown as
    /// interrupted at `t = 0`.
    pub cancel: Option<&'a AtomicBool>,
    /// Called when a job starts (`time` 0), once per simulated second of it, and when it ends.
    pub progress: Option<ProgressHook<'a>>,
}

/// Largest number of worker threads a batch accepts (`workers`): far above any core count this
/// runs on, low enough that starting the pool is cheap (every thread costs a stack and a start).
pub const MAX_WORKERS: usize = 256;

/// Runs `jobs`; one result per job, in input order. Fails as a whole only for `workers` = `Some(0)`
/// or above [`MAX_WORKERS`], or when the worker threads cannot be started.
pub fn run_batch(jobs: &[Job], options: &BatchOptions<'_>) -> Result<Vec<Result<Flight>>> {
    Ok(run_batch_logged(jobs, options)?
        .into_iter()
        .map(|r| r.and_then(|(flight, logged)| logged.map(|()| flight)))
        .collect())
}

/// One job's outcome in [`run_batch_logged`]: `Err` if the flight could not be flown (or its log
/// not even created), else the flight and the result of its log.
pub type LoggedFlight = Result<(Flight, Result<()>)>;

/// [`run_batch`], keeping each flight whose log alone failed ([`Job::run_logged`]): per job, `Err`
/// if the flight could not be flown (or its log not even created), else the flight and the
/// result of its log.
pub fn run_batch_logged(jobs: &[Job], options: &BatchOptions<'_>) -> Result<Vec<LoggedFlight>> {
    let fly = || -> Vec<LoggedFlight> {
        jobs.par_iter()
            .enumerate()
            .map(|(index, job)| fly_one(index, job, options))
            .collect()
    };
    match options.workers {
        None => Ok(fly()),
        Some(n) if !(1..=MAX_WORKERS).contains(&n) => Err(SimError::invalid_input(
            "workers",
            n,
            format!("1 <= workers <= {MAX_WORKERS} (or none for one per core)"),
        )),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(n.min(jobs.len()).max(1))
                .build()
                .map_err(|e| {
                    SimError::Io(std::io::Error::other(format!(
                        "cannot start worker threads: {e}"
                    )))
                })?;
            Ok(pool.install(fly))
        }
    }
}

fn fly_one(index: usize, job: &Job, options: &BatchOptions<'_>) -> LoggedFlight {
    let report = |time: f64, done: bool| {
        if let Some(p) = options.progress {
            p(JobProgress { index, time, done });
        }
    };
    let progress = |t: f64| report(t, false);
    let hooks = RunHooks {
        progress: Some(&progress),
        cancel: options.cancel,
        samples: None,
    };
    let result = job.run_logged(hooks);
    report(result.as_ref().map_or(0.0, |(f, _)| f.duration), true);
    result
}

/// Flies several controllers on the same config in parallel (the batch runner on rayon's global
/// pool); results in input order, the first failure as the error. `hooks.progress` receives every
/// flight's simulated time, `hooks.cancel` stops them all; `hooks.samples` is not used.
pub fn compare(
    config: &SimConfig,
    controllers: &[ControllerKind],
    hooks: RunHooks<'_>,
) -> Result<Vec<Flight>> {
    if controllers.is_empty() {
        return Err(SimError::invalid_input(
            "controllers",
            "[]",
            "at least one controller",
        ));
    }
    let jobs: Vec<Job> = controllers
        .iter()
        .map(|&c| Job::new(config.clone(), c))
        .collect();
    let progress = |p: JobProgress| {
        if let Some(f) = hooks.progress.filter(|_| !p.done) {
            f(p.time);
        }
    };
    let options = BatchOptions {
        workers: None,
        cancel: hooks.cancel,
        progress: Some(&progress),
    };
    run_batch(&jobs, &options)?.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeSet;
    use std::sync::Mutex;
    use std::sync::atomic::Ordering;

    use super::*;
    use crate::flight::EndReason;

    fn short(duration: f64, seed: u64) -> SimConfig {
        let mut c = SimConfig::paper();
        c.scenario.duration = duration;
        c.seed = seed;
        c
    }

    #[test]
    fn results_in_input_order_and_equal_to_single_runs() {
        let jobs: Vec<Job> = (0..5)
            .map(|i| {
                Job::new(
                    short(0.5 + 0.25 * i as f64, i),
                    ControllerKind::ALL[i as usize],
                )
            })
            .collect();
        let out = run_batch(
            &jobs,
            &BatchOptions {
                workers: Some(3),
                ..Default::default()
            },
        )
        .unwrap();
        assert_eq!(out.len(), jobs.len());
        for (job, r) in jobs.iter().zip(out) {
            let f = r.unwrap();
            let alone = simulate(&job.config, job.controller, RunHooks::default()).unwrap();
            assert_eq!(f.controller, job.controller);
            assert_eq!(f.config.seed, job.config.seed);
            assert_eq!(f.record, alone.record);
        }
    }

    #[test]
    fn workers_are_bounded_and_every_job_reports() {
        let jobs: Vec<Job> = (0..6)
            .map(|i| Job::new(short(2.0, i), ControllerKind::Vdo))
            .collect();
        let active = Mutex::new((BTreeSet::new(), 0usize, BTreeSet::new(), Vec::new()));
        let progress = |p: JobProgress| {
            let mut a = active.lock().unwrap();
            if let Some(i) = rayon::current_thread_index() {
                a.0.insert(i);
            }
            if p.done {
                a.2.remove(&p.index);
                a.3.push(p.index);
            } else {
                a.2.insert(p.index);
                a.1 = a.1.max(a.2.len());
            }
        };
        let out = run_batch(
            &jobs,
            &BatchOptions {
                workers: Some(2),
                progress: Some(&progress),
                ..Default::default()
            },
        )
        .unwrap();
        assert!(out.iter().all(|r| r.is_ok()));
        let (threads, max_active, running, mut done) = active.into_inner().unwrap();
        assert!(threads.len() <= 2, "{threads:?}");
        assert!((1..=2).contains(&max_active), "{max_active}");
        assert!(running.is_empty());
        done.sort_unstable();
        assert_eq!(done, (0..6).collect::<Vec<_>>());
        let none = run_batch(
            &jobs,
            &BatchOptions {
                workers: Some(0),
                ..Default::default()
            },
        );
        assert!(none.unwrap_err().to_string().contains("workers"));
    }

    #[test]
    fn one_cancel_flag_stops_every_job_and_failures_stay_per_job() {
        let cancel = AtomicBool::new(false);
        let mut bad = short(1.0, 0);
        bad.run.rotational_hz = 333;
        let jobs = vec![
            Job::new(short(30.0, 1), ControllerKind::Vdo),
            Job::new(bad, ControllerKind::Vdo),
            Job::new(short(30.0, 2), ControllerKind::Ndo),
        ];
        // cancel as soon as a job has flown one simulated second
        let progress = |p: JobProgress| {
            if p.time >= 1.0 {
                cancel.store(true, Ordering::Relaxed);
            }
        };
        let out = run_batch(
            &jobs,
            &BatchOptions {
                workers: Some(3),
                cancel: Some(&cancel),
                progress: Some(&progress),
            },
        )
        .unwrap();
        assert!(
            out[1]
                .as_ref()
                .unwrap_err()
                .to_string()
                .contains("rotational_hz")
        );
        for i in [0, 2] {
            let f = out[i].as_ref().unwrap();
            assert_eq!(f.end_reason, EndReason::Interrupted);
            assert!(f.duration < 30.0);
        }
    }
}
