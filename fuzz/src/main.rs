//! Stable-Rust fuzz driver of vdrone: the closest alternative to cargo-fuzz that needs no nightly.
//!
//! For each target it runs the corpus (`--corpus DIR/<target>/*`), then `--runs` inputs, each
//! either
//! random bytes or a mutation (bit flips, special float bit patterns, insertions, deletions,
//! duplications, splices) of a corpus entry, seeded (`--seed`), through [`vd_fuzz::run`]. A panic
//! or
//! a violated invariant is a crash: the input is written to `--artifacts DIR/<target>/crash-<hash>`
//! and the run fails. Inputs that reach a new outcome feature are kept; `--corpus-out DIR` writes
//! the
//! minimised corpus (the smallest inputs that together reach every feature seen).
//!
//! ```text
//! vd-fuzz [--target all|NAME[,NAME...]] [--runs N] [--seed S] [--max-len BYTES]
//!         [--corpus DIR] [--corpus-out DIR] [--artifacts DIR] [--replay FILE...]
//! ```

use std::collections::BTreeSet;
use std::panic::{self, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use vd_fuzz::{Features, SPECIAL, Target};

/// splitmix64: small, seeded, reproducible.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: usize) -> usize {
        if n == 0 {
            0
        } else {
            (self.next() % n as u64) as usize
        }
    }
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
}

fn fnv(data: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in data {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// One to four libFuzzer-style mutations of `input`.
fn mutate(rng: &mut Rng, input: &[u8], corpus: &[Vec<u8>], max_len: usize) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..1 + rng.below(4) {
        match rng.below(9) {
            0 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] ^= 1 << rng.below(8);
            }
            1 if !v.is_empty() => {
                let i = rng.below(v.len());
                v[i] = [0x00, 0xFF, 0x7F, 0x80, 0x01, rng.next() as u8][rng.below(6)];
            }
            2 => {
                // a special float's bytes, anywhere
                let x = SPECIAL[rng.below(SPECIAL.len())].to_bits().to_le_bytes();
                let i = rng.below(v.len() + 1);
                for (k, b) in x.iter().enumerate() {
                    match v.get_mut(i + k) {
                        Some(slot) => *slot = *b,
                        None => v.push(*b),
                    }
                }
            }
            3 => {
                let i = rng.below(v.len() + 1);
                let n = 1 + rng.below(16);
                let ins = rng.bytes(n);
                v.splice(i..i, ins);
            }
            4 if !v.is_empty() => {
                let i = rng.below(v.len());
                let n = 1 + rng.below((v.len() - i).min(16));
                v.drain(i..i + n);
            }
            5 if !v.is_empty() => {
                let i = rng.below(v.len());
                let n = 1 + rng.below((v.len() - i).min(32));
                let chunk = v[i..i + n].to_vec();
                let j = rng.below(v.len() + 1);
                v.splice(j..j, chunk);
            }
            6 if !corpus.is_empty() => {
                let other = &corpus[rng.below(corpus.len())];
                let cut = rng.below(v.len() + 1);
                let from = rng.below(other.len() + 1);
                v.truncate(cut);
                v.extend_from_slice(&other[from..]);
            }
            7 if !v.is_empty() => v.truncate(rng.below(v.len())),
            _ => {
                let n = 1 + rng.below(8);
                let extra = rng.bytes(n);
                v.extend(extra);
            }
        }
    }
    v.truncate(max_len);
    v
}

struct Options {
    targets: Vec<Target>,
    runs: u64,
    seed: u64,
    max_len: usize,
    corpus: Option<PathBuf>,
    corpus_out: Option<PathBuf>,
    artifacts: PathBuf,
    replay: Vec<PathBuf>,
}

fn parse_args() -> Result<Options, String> {
    let mut o = Options {
        targets: Target::ALL.to_vec(),
        runs: 20_000,
        seed: 1,
        max_len: 4096,
        corpus: None,
        corpus_out: None,
        artifacts: PathBuf::from("fuzz/artifacts"),
        replay: Vec::new(),
    };
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or(format!("{a} needs a value"));
        match a.as_str() {
            "--target" => {
                let v = value()?;
                o.targets = if v == "all" {
                    Target::ALL.to_vec()
                } else {
                    v.split(',')
                        .map(|n| Target::from_name(n).ok_or(format!("unknown target `{n}`")))
                        .collect::<Result<_, _>>()?
                };
            }
            "--runs" => o.runs = value()?.parse().map_err(|e| format!("--runs: {e}"))?,
            "--seed" => o.seed = value()?.parse().map_err(|e| format!("--seed: {e}"))?,
            "--max-len" => o.max_len = value()?.parse().map_err(|e| format!("--max-len: {e}"))?,
            "--corpus" => o.corpus = Some(PathBuf::from(value()?)),
            "--corpus-out" => o.corpus_out = Some(PathBuf::from(value()?)),
            "--artifacts" => o.artifacts = PathBuf::from(value()?),
            "--replay" => o.replay.push(PathBuf::from(value()?)),
            "-h" | "--help" => {
                return Err(
                    "usage: vd-fuzz [--target all|NAME[,NAME]] [--runs N] [--seed S] \
                            [--max-len B] [--corpus DIR] [--corpus-out DIR] [--artifacts DIR] \
                            [--replay FILE]"
                        .into(),
                );
            }
            _ => return Err(format!("unknown argument `{a}`")),
        }
    }
    Ok(o)
}

/// Runs one input; `Err(message)` if it panicked (a crash).
fn execute(target: Target, data: &[u8], features: &mut Features) -> Result<(), String> {
    panic::catch_unwind(AssertUnwindSafe(|| vd_fuzz::run(target, data, features))).map_err(|e| {
        e.downcast_ref::<String>()
            .cloned()
            .or_else(|| e.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_else(|| "panic with a non-string payload".into())
    })
}

fn read_dir_files(dir: &Path) -> Vec<Vec<u8>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    paths.sort();
    paths
        .into_iter()
        .filter(|p| p.is_file())
        .filter_map(|p| std::fs::read(p).ok())
        .collect()
}

struct Report {
    executions: u64,
    crashes: u64,
    corpus_in: usize,
    corpus_out: usize,
    features: usize,
    seconds: f64,
}

fn fuzz(target: Target, o: &Options) -> Report {
    let started = Instant::now();
    let mut rng = Rng(o.seed ^ fnv(target.name().as_bytes()));
    let seeds = o
        .corpus
        .as_ref()
        .map(|d| read_dir_files(&d.join(target.name())))
        .unwrap_or_default();
    let corpus_in = seeds.len();
    let mut seen: BTreeSet<u64> = BTreeSet::new();
    // (input, its features), every input that added a feature
    let mut kept: Vec<(Vec<u8>, BTreeSet<u64>)> = Vec::new();
    let mut pool: Vec<Vec<u8>> = Vec::new();
    let mut crashes = 0u64;
    let mut crash_hashes = BTreeSet::new();
    let mut executions = 0u64;
    let mut one = |data: Vec<u8>,
                   seen: &mut BTreeSet<u64>,
                   kept: &mut Vec<(Vec<u8>, BTreeSet<u64>)>,
                   pool: &mut Vec<Vec<u8>>| {
        let mut f = Features::default();
        executions += 1;
        match execute(target, &data, &mut f) {
            Ok(()) => {
                if f.set.iter().any(|x| !seen.contains(x)) {
                    seen.extend(f.set.iter().copied());
                    pool.push(data.clone());
                    kept.push((data, f.set));
                }
            }
            Err(msg) => {
                let h = fnv(&data);
                if crash_hashes.insert(h) {
                    crashes += 1;
                    let dir = o.artifacts.join(target.name());
                    let _ = std::fs::create_dir_all(&dir);
                    let path = dir.join(format!("crash-{h:016x}"));
                    let _ = std::fs::write(&path, &data);
                    let first = msg.lines().next().unwrap_or("");
                    let short: String = first.chars().take(240).collect();
                    eprintln!("CRASH {}: {short} ({})", target.name(), path.display());
                }
            }
        }
    };
    one(Vec::new(), &mut seen, &mut kept, &mut pool);
    for s in seeds {
        one(s, &mut seen, &mut kept, &mut pool);
    }
    for _ in 0..o.runs {
        let data = if !pool.is_empty() && rng.below(10) < 8 {
            let base = pool[rng.below(pool.len())].clone();
            mutate(&mut rng, &base, &pool, o.max_len)
        } else {
            let n = rng.below(o.max_len.min(512) + 1);
            rng.bytes(n)
        };
        one(data, &mut seen, &mut kept, &mut pool);
    }
    // minimise: smallest inputs first, keep one if it covers a feature not yet covered
    kept.sort_by(|a, b| a.0.len().cmp(&b.0.len()).then(a.0.cmp(&b.0)));
    let mut covered = BTreeSet::new();
    let mut minimal: Vec<&Vec<u8>> = Vec::new();
    for (data, f) in &kept {
        if f.iter().any(|x| !covered.contains(x)) {
            covered.extend(f.iter().copied());
            minimal.push(data);
        }
    }
    if let Some(out) = &o.corpus_out {
        let dir = out.join(target.name());
        let _ = std::fs::create_dir_all(&dir);
        // replace the driver's own files; keep others (e.g. libFuzzer's)
        for e in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
            if e.file_name().to_string_lossy().starts_with("min-") {
                let _ = std::fs::remove_file(e.path());
            }
        }
        for data in &minimal {
            let _ = std::fs::write(dir.join(format!("min-{:016x}", fnv(data))), data);
        }
    }
    Report {
        executions,
        crashes,
        corpus_in,
        corpus_out: minimal.len(),
        features: seen.len(),
        seconds: started.elapsed().as_secs_f64(),
    }
}

fn main() -> ExitCode {
    let o = match parse_args() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    // crashes are reported by the driver, not by the default hook
    panic::set_hook(Box::new(|_| {}));
    if !o.replay.is_empty() {
        let mut failed = false;
        for path in &o.replay {
            let Ok(data) = std::fs::read(path) else {
                eprintln!("cannot read {}", path.display());
                return ExitCode::from(2);
            };
            for t in &o.targets {
                if let Err(msg) = execute(*t, &data, &mut Features::default()) {
                    failed = true;
                    println!("{} {}: CRASH {msg}", t.name(), path.display());
                }
            }
        }
        return if failed {
            ExitCode::FAILURE
        } else {
            ExitCode::SUCCESS
        };
    }
    let mut total_crashes = 0;
    println!(
        "{:<20} {:>10} {:>8} {:>7} {:>8} {:>9} {:>8}",
        "target", "execs", "crashes", "corpus", "min-out", "features", "execs/s"
    );
    for t in &o.targets {
        let r = fuzz(*t, &o);
        total_crashes += r.crashes;
        println!(
            "{:<20} {:>10} {:>8} {:>7} {:>8} {:>9} {:>8.0}",
            t.name(),
            r.executions,
            r.crashes,
            r.corpus_in,
            r.corpus_out,
            r.features,
            r.executions as f64 / r.seconds.max(1e-9)
        );
    }
    if total_crashes > 0 {
        println!(
            "{total_crashes} crash(es); inputs in {}",
            o.artifacts.display()
        );
        ExitCode::FAILURE
    } else {
        println!("no crashes");
        ExitCode::SUCCESS
    }
}
