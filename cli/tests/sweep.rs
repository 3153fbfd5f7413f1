//! `ballbot sweep` is reproducible, and splits into shards without changing a number: the same
//! seeds give the same numbers whatever the number of threads; shards merged give the
//! single-machine `sweep.json` byte for byte; a shard killed mid-way and resumed loses nothing;
//! a merge that misses runs or meets two different results of one run says so and writes
//! nothing.

mod cosim_common;

use cli::commands::sweep::{self, MergeArgs, Shard, SweepArgs};
use cosim_common::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn args(out: PathBuf, first_seed: u64, seeds: u64, threads: usize) -> SweepArgs {
    SweepArgs {
        scenario: Some(scenario("rest_to_rest")),
        seeds: Some(seeds),
        first_seed,
        controllers: vec!["hsmc-eso".into(), "lqr-3d".into()],
        out: Some(out),
        duration: Some(8.0),
        threads: Some(threads),
        max_push: 40.0,
        param_spread: 0.2,
        noise: true,
        movers: sweep::MoverCount::fixed(0),
        shard: None,
        resume: false,
        slurm: None,
        write_scenarios: false,
    }
}

fn whole(args: &SweepArgs) -> sweep::SweepResult {
    sweep::run(args).expect("sweep").expect("a whole sweep has a result")
}

fn shard(mut args: SweepArgs, index: u64, count: u64) -> SweepArgs {
    args.shard = Some(Shard { index, count });
    args
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn merge(dirs: &[PathBuf], out: &Path) -> anyhow::Result<sweep::SweepResult> {
    sweep::merge_folders(&MergeArgs { dirs: dirs.to_vec(), out: Some(out.to_path_buf()) })
}

#[test]
fn same_seeds_same_numbers_on_any_number_of_threads() {
    let dir = TestDir::new("sweep-threads");
    let one = whole(&args(dir.join("one"), 11, 3, 1));
    let two = whole(&args(dir.join("two"), 11, 3, 2));
    let other = whole(&args(dir.join("other"), 12, 3, 2));

    assert_eq!(one.runs.len(), 6);
    assert!(one.runs.iter().all(|r| r.result.is_some()), "{:?}", one.runs);
    assert_eq!(one, two, "same seeds, different thread counts");
    assert_eq!(
        whole(&args(dir.join("one"), 11, 3, 2)),
        one,
        "the same sweep again, from its folder"
    );
    assert_eq!(read(&dir.join("one/sweep.json")), read(&dir.join("two/sweep.json")));
    assert_eq!(read(&dir.join("one/sweep.md")), read(&dir.join("two/sweep.md")));

    // Seeds 12, 13 are shared with the first sweep (11, 12, 13): same variation, same result.
    for seed in [12, 13] {
        let pick = |s: &sweep::SweepResult| {
            s.runs.iter().filter(|r| r.seed == seed).cloned().collect::<Vec<_>>()
        };
        assert_eq!(pick(&one), pick(&other), "seed {seed}");
    }
    // Seed 11 and seed 14 differ, in the variation and in the numbers.
    assert_ne!(one.variations[0], other.variations[2]);
    assert_ne!(one.runs[0].result, other.runs[4].result);

    // The fraction inside the bound counts the runs whose max tilt stayed within it (with the
    // stated discretisation allowance).
    let bound = one.tilt_bound_rad + sweep::TILT_TOLERANCE_RAD;
    for d in &one.distributions {
        let key = if d.controller == "HSMC-ESO" { "hsmc-eso" } else { "lqr-3d" };
        let inside = one
            .runs
            .iter()
            .filter(|r| r.controller == key)
            .filter(|r| r.result.as_ref().is_some_and(|x| x.max_tilt_rad <= bound))
            .count();
        assert_eq!(d.inside_bound, inside, "{}", d.controller);
        assert_eq!(d.fraction_inside_bound, inside as f64 / 3.0);
    }
}

/// Shards 0/3, 1/3 and 2/3 (each on its own thread count), merged, are the whole sweep; and a
/// merge short of a shard, or with one run's result changed in a copy, fails naming them.
#[test]
fn shards_merged_are_the_whole_sweep_byte_for_byte() {
    let dir = TestDir::new("sweep-shards");
    let base = args(dir.join("whole"), 5, 7, 2);
    let single = whole(&base);
    let shards: Vec<PathBuf> =
        (0..3).map(|i| dir.join("shards").join(format!("shard-{i}"))).collect();
    for (i, out) in shards.iter().enumerate() {
        let mut a = shard(base.clone(), i as u64, 3);
        a.out = Some(out.clone());
        a.threads = Some(1 + i % 2);
        assert!(sweep::run(&a).expect("shard").is_none(), "a shard has no result of its own");
        let folder = sweep::ShardFolder::read(out).expect("shard folder");
        let mut indices: Vec<u64> = folder.lines.iter().map(|l| l.index).collect();
        indices.sort_unstable();
        indices.dedup();
        let expected: Vec<u64> = (0..7).filter(|k| k % 3 == i as u64).collect();
        assert_eq!(indices, expected, "shard {i}/3 runs its own indices only");
        assert_eq!(folder.lines.len() as u64, folder.total_runs());
    }
    let merged = merge(&[dir.join("shards")], &dir.join("merged")).expect("merge");
    assert_eq!(merged, single);
    assert_eq!(read(&dir.join("merged/sweep.json")), read(&dir.join("whole/sweep.json")));
    assert_eq!(read(&dir.join("merged/sweep.md")), read(&dir.join("whole/sweep.md")));

    let short = merge(&shards[..2], &dir.join("short")).expect_err("shard 2 is missing");
    let text = format!("{short:#}");
    assert!(text.contains("hsmc-eso: 2 of 7 runs missing (indices 2, 5)"), "{text}");
    assert!(!dir.join("short/sweep.json").exists(), "nothing written");

    // A copy of shard 1 is counted once; the copy with one metric changed is refused.
    let copy = dir.join("copy");
    std::fs::create_dir_all(&copy).unwrap();
    for file in ["manifest.json", "runs.jsonl"] {
        std::fs::copy(shards[1].join(file), copy.join(file)).unwrap();
    }
    let mut all = shards.clone();
    all.push(copy.clone());
    assert_eq!(merge(&all, &dir.join("twice")).expect("a copy merges"), single);
    let lines = String::from_utf8(read(&copy.join("runs.jsonl"))).unwrap();
    let changed = lines.replacen("\"max_tilt_rad\":0.", "\"max_tilt_rad\":1.", 1);
    assert_ne!(changed, lines);
    std::fs::write(copy.join("runs.jsonl"), changed).unwrap();
    let text = format!("{:#}", merge(&all, &dir.join("conflict")).expect_err("two results"));
    assert!(text.contains("with different results"), "{text}");
}

/// The runs in a shard's journal, and whether its last line is cut short.
fn journal(dir: &Path) -> (usize, bool) {
    let bytes = std::fs::read(dir.join("runs.jsonl")).unwrap_or_default();
    (bytes.iter().filter(|&&b| b == b'\n').count(), bytes.last().is_some_and(|&b| b != b'\n'))
}

/// A shard run by the binary, killed with SIGKILL after its first runs, then cut mid-line as a
/// kill in a write would leave it: `status` says so, a restart without --resume is refused
/// and changes nothing, one with --resume of another sweep is refused, and --resume finishes
/// it; merged with the other shards it is the whole sweep.
#[test]
fn a_killed_shard_resumes_to_the_same_result() {
    let _serial = serial();
    let dir = TestDir::new("sweep-kill");
    let base = args(dir.join("whole"), 21, 9, 2);
    whole(&base);
    let killed = dir.join("shards/shard-1");
    let cli = |extra: &[&str]| {
        let mut a = vec!["sweep", "scenarios/rest_to_rest.toml", "--seeds", "9", "--first-seed"];
        a.extend(["21", "--controllers", "hsmc-eso,lqr-3d", "--duration", "8", "--noise"]);
        a.extend(["--threads", "1", "--shard", "1/3", "--out", killed.to_str().unwrap()]);
        a.extend(extra);
        a.iter().map(|s| s.to_string()).collect::<Vec<_>>()
    };
    let mut child = ballbot()
        .args(cli(&[]))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("start shard");
    let deadline = Instant::now() + Duration::from_secs(60);
    while journal(&killed).0 < 2 {
        assert!(Instant::now() < deadline, "the shard wrote no runs in 60 s");
        assert!(child.try_wait().unwrap().is_none(), "the shard ended before it was killed");
        std::thread::sleep(Duration::from_millis(5));
    }
    signal(child.id(), "KILL");
    child.wait().unwrap();
    let (done, _) = journal(&killed);
    assert!(done < 6, "killed before its 6 runs were done ({done})");
    let text = String::from_utf8(read(&killed.join("runs.jsonl"))).unwrap();
    let first = text.lines().next().unwrap();
    let cut = format!("{text}{}", &first[..first.len() / 2]);
    std::fs::write(killed.join("runs.jsonl"), &cut).unwrap();

    let status = run(&["sweep", "status", dir.join("shards").to_str().unwrap()]);
    status.assert_ok("sweep status");
    assert!(status.stdout.contains(&format!("shard 1/3, {done}/6 runs done")), "{}", status.stdout);
    assert!(status.stdout.contains("cut short"), "{}", status.stdout);
    let missing = "shard folders missing: I = 0, 2 of --shard I/3";
    assert!(status.stdout.contains(missing), "{}", status.stdout);

    let refused = run(&cli(&[]).iter().map(String::as_str).collect::<Vec<_>>());
    assert!(!refused.status.success());
    assert!(
        refused.stderr.contains(&format!("already holds {done} of the 6 runs")),
        "{}",
        refused.stderr
    );
    assert!(refused.stderr.contains("pass --resume"), "{}", refused.stderr);
    assert_eq!(String::from_utf8(read(&killed.join("runs.jsonl"))).unwrap(), cut, "unchanged");
    let mut other = cli(&["--resume"]);
    other[3] = "30".into(); // --seeds 30
    let other = run(&other.iter().map(String::as_str).collect::<Vec<_>>());
    assert!(other.stderr.contains("holds another sweep: the seeds differ"), "{}", other.stderr);
    let spread = run(&[cli(&["--resume"]), vec!["--param-spread".into(), "0.3".into()]]
        .concat()
        .iter()
        .map(String::as_str)
        .collect::<Vec<_>>());
    let differ = "--param-spread 0.3, --max-push 40 N (at 0.3 to 0.7 m, starting at 0.05 to \
                  0.7 of the run, for 0.1 s), --noise (std dev";
    assert!(spread.stderr.contains("the variation ranges differ (--param-spread "));
    assert!(spread.stderr.contains(differ), "{}", spread.stderr);
    assert!(!spread.stderr.contains("Ranges {"), "no Rust struct: {}", spread.stderr);

    run(&cli(&["--resume"]).iter().map(String::as_str).collect::<Vec<_>>()).assert_ok("resume");
    assert_eq!(journal(&killed), (6, false), "every run once, the cut line redone");
    // A complete shard started again (the same command, without --resume) runs nothing.
    run(&cli(&[]).iter().map(String::as_str).collect::<Vec<_>>()).assert_ok("rerun");
    assert_eq!(journal(&killed), (6, false), "nothing run twice");
    for i in [0, 2] {
        let mut a = shard(base.clone(), i, 3);
        a.out = Some(dir.join("shards").join(format!("shard-{i}")));
        sweep::run(&a).expect("shard");
    }
    merge(&[dir.join("shards")], &dir.join("merged")).expect("merge");
    assert_eq!(read(&dir.join("merged/sweep.json")), read(&dir.join("whole/sweep.json")));
}
