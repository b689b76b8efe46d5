//! The commands of docs/realtime.md are the ones that are tested: every
//! ```` ```sh ```` block preceded by a `<!-- ci: … -->` line is run by bash,
//! line for line as printed, with this build's `neuroctl` first on PATH, in
//! a fresh directory, under a time limit (the whole process group is killed
//! past it). Runs of these blocks in several checkouts on one machine take
//! turns (`flock`): the blocks use a fixed port, as a reader would.
//!
//! What must hold whatever the machine's load: every line succeeds (exit 0),
//! every `--out` directory has a `result.json` with timing measured and the
//! safe command sent. A run that ended in a fault passes only when the
//! machine missed deadlines in it (then the test says so): the docs
//! themselves say what a loaded machine does.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_neuroctl");
/// The marker line before a tested block.
const MARKER: &str = "<!-- ci:";
/// How long one block may run (its runs last 3 s; a loaded 2-core machine
/// and a debug build are slower to start, write and plot).
const BLOCK_DEADLINE: Duration = Duration::from_secs(90);
/// Where the blocks of several checkouts take turns.
const LOCK: &str = "/tmp/neuroctl-realtime-docs.lock";

fn doc() -> String {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/realtime.md");
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The marked ```sh blocks, as printed.
fn tested_blocks(text: &str) -> Vec<String> {
    let lines: Vec<&str> = text.lines().collect();
    let mut blocks = Vec::new();
    for (i, l) in lines.iter().enumerate() {
        if l.starts_with(MARKER) {
            assert_eq!(
                lines.get(i + 1).copied(),
                Some("```sh"),
                "line {}: the marker must precede a ```sh block",
                i + 1
            );
            let body: Vec<&str> = lines[i + 2..].iter().take_while(|l| **l != "```").copied().collect();
            assert!(i + 2 + body.len() < lines.len(), "line {}: the block is not closed", i + 1);
            blocks.push(body.join("\n") + "\n");
        }
    }
    blocks
}

/// The `--out DIR` arguments of a block (the shell words after `--out`).
fn out_dirs(block: &str) -> Vec<String> {
    let words: Vec<&str> = block.split_whitespace().collect();
    words.windows(2).filter(|w| w[0] == "--out").map(|w| w[1].to_string()).collect()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-realtime-docs-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Sends SIGKILL to the process group `pgid` that this test created for a
/// block (never to any other: not 0, 1, or this test's own group).
fn kill_group(pgid: u32) {
    let pgid = libc::pid_t::try_from(pgid).expect("a pid");
    // SAFETY: getpgrp takes no arguments.
    let own = unsafe { libc::getpgrp() };
    assert!(pgid > 1 && pgid != own, "refusing to signal process group {pgid}");
    // SAFETY: killpg takes a process group id (checked above) and a signal.
    unsafe { libc::killpg(pgid, libc::SIGKILL) };
}

/// Runs `block` with bash in `dir`, in a process group of its own; its
/// exit code and output.
fn run_block(block: &str, dir: &Path) -> (Option<i32>, String) {
    use std::os::unix::process::CommandExt;
    let bin_dir = Path::new(BIN).parent().unwrap();
    let path = format!("{}:{}", bin_dir.display(), std::env::var("PATH").unwrap_or_default());
    let log = dir.join("output.txt");
    let child = Command::new("flock")
        .args([LOCK, "bash", "-e", "-c", block])
        .current_dir(dir)
        .env("PATH", path)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&log).unwrap())
        .stderr(std::fs::File::create(dir.join("stderr.txt")).unwrap())
        .process_group(0)
        .spawn();
    let mut child = child.expect("flock and bash run");
    // process_group(0): the group's id is the child's pid.
    let group = child.id();
    let t0 = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t0.elapsed() > BLOCK_DEADLINE {
            // The block and everything it started (a rig in the background).
            kill_group(group);
            let _ = child.wait();
            let out = std::fs::read_to_string(&log).unwrap_or_default();
            panic!("the block ran longer than {BLOCK_DEADLINE:?}: killed\n{block}\n{out}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    // A block that failed may leave a process running (a rig waiting for a
    // controller that never came); one that succeeded waited for its own.
    if !status.success() {
        kill_group(group);
    }
    let out = std::fs::read_to_string(&log).unwrap_or_default()
        + &std::fs::read_to_string(dir.join("stderr.txt")).unwrap_or_default();
    (status.code(), out)
}

#[test]
fn the_docs_mark_the_real_time_commands_for_this_test() {
    let blocks = tested_blocks(&doc());
    assert!(
        blocks.len() >= 2,
        "docs/realtime.md marks {} blocks; it shows the rig pair and the in-process run",
        blocks.len()
    );
    let all = blocks.concat();
    for needle in ["neuroctl rig ", "neuroctl rt ", "--rig udp://", "--rig sim"] {
        assert!(all.contains(needle), "no tested block runs `{needle}`");
    }
    for b in &blocks {
        assert!(!out_dirs(b).is_empty(), "every tested block writes with --out: {b}");
    }
}

#[test]
fn the_real_time_commands_of_the_docs_run_as_printed() {
    for (i, block) in tested_blocks(&doc()).iter().enumerate() {
        let dir = tmp(&format!("block{i}"));
        let t0 = Instant::now();
        let (code, out) = run_block(block, &dir);
        let wall = t0.elapsed().as_secs_f64();
        assert_eq!(code, Some(0), "block {i} failed:\n{block}\n{out}");
        for o in out_dirs(block) {
            let p = dir.join(&o).join("result.json");
            let r: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("block {i}: {}: {e}\n{out}", p.display())),
            )
            .unwrap();
            let t = &r["metrics"]["timing"];
            assert!(t["samples"].as_u64().unwrap_or(0) > 0, "block {i}: no sample ran\n{out}");
            assert!(t["compute_us"]["count"].as_u64().unwrap_or(0) > 0, "block {i}: no timing\n{out}");
            assert_eq!(t["safe_command_sent"], true, "block {i}\n{out}");
            if r["status"] != "ok" {
                let misses = t["deadline_misses"].as_u64().unwrap_or(0);
                assert!(misses > 0, "block {i}: a fault with no deadline missed: {}\n{out}", r["fault"]);
                println!("block {i}: NOTE this machine missed {misses} deadlines; the run ended: {}", r["fault"]);
            }
            println!(
                "block {i} ({wall:.1} s): {} {}, {} samples, {} deadline misses, wake-up p99 {:.1} µs, SCHED_FIFO {}",
                r["scenario"],
                r["status"],
                t["samples"],
                t["deadline_misses"],
                t["wake_latency_us"]["p99"].as_f64().unwrap_or(f64::NAN),
                t["sched_fifo"]
            );
        }
    }
}
