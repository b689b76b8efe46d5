//! `neuroctl rt` and `neuroctl rig` where they would meet a real rig: a
//! fake rig on loopback that answers NaN, ±∞, out-of-range or replayed
//! measurements; a controller started before its rig; runs shorter than
//! the scenario's metric windows; the rig interrupted. Bounded in time
//! (every process is waited for with a deadline and killed past it), at a
//! relaxed sample period (10 ms) where the test is not about timing, and
//! without real-time priority, so a loaded machine does not change the
//! outcome.

use std::io::{BufRead, BufReader};
use std::net::{SocketAddr, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Output, Stdio};
use std::time::{Duration, Instant};

use neuroctl_rt::protocol::{decode, encode, hello_reply, Kind, Packet, SIZE};

const BIN: &str = env!("CARGO_BIN_EXE_neuroctl");
/// How long any process of these tests may run (generous: a loaded 2-core machine).
const DEADLINE: Duration = Duration::from_secs(60);
/// The maglev sine at T = 50 ms for the fake rig (it answers constant
/// values, so the plant's stability does not matter): the filters below the
/// Nyquist frequency, enough RK4 sub-steps for the scenario's check. At 50 ms
/// a loaded machine's scheduling delays (a few ms) are far from a deadline,
/// and the silence limit (2 samples) is 100 ms.
const RELAXED: [&str; 8] = [
    "--set",
    "sim.dt_s=0.05",
    "--set",
    "sim.n_sub=130",
    "--set",
    "controller.output_filter_hz=5",
    "--set",
    "controller.measurement_filter_hz=5",
];

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-rt-safety-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// Waits for `child` until [`DEADLINE`]; kills it past that (and fails).
fn wait(mut child: Child, what: &str) -> Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > DEADLINE {
            let _ = child.kill();
            panic!("{what} still running after {DEADLINE:?}: killed");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn spawn(args: &[&str]) -> Child {
    Command::new(BIN).args(args).stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("runs")
}

/// A port nobody listens on now (bound and released).
fn free_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// What a fake rig answers from sample `BAD` on.
#[derive(Debug, Clone, Copy)]
enum Bad {
    /// This value as the measurement.
    Value(f64),
    /// A valid measurement with the sequence number of ten samples ago.
    Replay,
}

const BAD: u64 = 50;

/// What the fake rig saw.
struct Seen {
    /// The commands whose answer was bad (the controller's after the first bad reading).
    after_bad: Vec<Packet>,
    /// The last command before the first bad answer.
    last_good: Option<Packet>,
    /// The STOP.
    stop: Option<Packet>,
}

/// A fake maglev rig on loopback: answers 2.5 V (inside the ADC's span)
/// until sample `BAD`, then `bad`, for every command, until STOP.
fn fake_rig(bad: Bad) -> (SocketAddr, std::thread::JoinHandle<Seen>) {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.set_read_timeout(Some(DEADLINE)).unwrap();
    let addr = sock.local_addr().unwrap();
    let mut ov: Vec<(String, String)> = Vec::new();
    for pair in RELAXED.chunks(2) {
        let (k, v) = pair[1].split_once('=').unwrap();
        ov.push((k.into(), v.into()));
    }
    let s = neuroctl_systems::load("maglev-sine-1hz", &ov).unwrap();
    let info = neuroctl_rt::systems::info_of(&s).unwrap();
    let h = std::thread::spawn(move || {
        let mut seen = Seen { after_bad: Vec::new(), last_good: None, stop: None };
        let mut b = [0u8; SIZE + 1];
        let mut out = [0u8; SIZE];
        let mut send = |p: &Packet, to| {
            encode(p, &mut out);
            sock.send_to(&out, to).unwrap();
        };
        while let Ok((n, from)) = sock.recv_from(&mut b) {
            let p = decode(&b[..n]).expect("the controller sends well-formed packets");
            match p.kind {
                Kind::Hello => send(&hello_reply(&info, "maglev-sine-1hz"), from),
                Kind::Start => send(&Packet::new(Kind::Measurement, 0).with_values(&[2.5]), from),
                Kind::Command => {
                    let next = p.seq + 1;
                    let mut m = Packet::new(Kind::Measurement, next).with_values(&[2.5]);
                    m.actuated[0] = p.values[0];
                    if next >= BAD {
                        seen.after_bad.push(p);
                        match bad {
                            Bad::Value(v) => m.values[0] = v,
                            Bad::Replay => m.seq = next - 10,
                        }
                    } else {
                        seen.last_good = Some(p);
                    }
                    send(&m, from);
                }
                Kind::Stop => {
                    seen.stop = Some(p);
                    send(&Packet::new(Kind::Stop, p.seq), from);
                    break;
                }
                _ => {}
            }
        }
        seen
    });
    (addr, h)
}

/// One case of the fake-rig test: `rt` against a fake rig that goes bad
/// at sample [`BAD`].
fn bad_rig_case(bad: Bad, rule: &str, value: &str) {
    let (addr, fake) = fake_rig(bad);
    let out = tmp(&format!("{bad:?}").replace(['(', ')', '.', '-'], "_"));
    let url = format!("udp://{addr}");
    let mut args = vec!["rt", "maglev-sine-1hz", "--controller", "pid", "--rig", &url, "--duration", "5"];
    args.extend(RELAXED);
    // `skip` and a budget one below a second's 20 slots: no timing ends the run.
    args.extend(["--on-overrun", "skip", "--max-misses", "19", "--no-rt-priority", "--fail-on-fault"]);
    args.extend(["--out", out.to_str().unwrap()]);
    let o = wait(spawn(&args), "rt");
    let seen = fake.join().unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr));
    assert_eq!(o.status.code(), Some(3), "{bad:?}: --fail-on-fault exits 3 on a fault\n{stdout}\n{stderr}");
    let r = read_json(&out.join("result.json"));
    let fault = r["fault"].as_str().unwrap_or_default();
    assert_eq!(r["status"], "fault", "{bad:?}");
    assert!(fault.contains(rule) && fault.contains(value), "{bad:?}: {fault}");
    // The second bad reading (sample BAD + 1) is the fault, its sample named once.
    assert!(fault.ends_with(&format!("(sample {})", BAD + 1)), "{bad:?}: {fault}");
    assert!(!fault.contains("at sample"), "{fault}");
    let t = &r["metrics"]["timing"];
    assert_eq!(t["reject_rule"], rule);
    assert_eq!(t["rejected_measurements"], 2);
    // The rig: the commands answered badly are the controller's last one
    // (from the last good reading, sample BAD − 1) and the same again for the
    // rejected sample BAD (a retransmission may repeat one); then the safe
    // command at once.
    let stop = seen.stop.expect("the rig got STOP");
    assert_eq!(stop.channel_values(), &[0.0], "the safe command 0 V");
    assert_eq!(stop.seq, BAD + 1, "STOP right after the sample that faulted");
    let mut seqs: Vec<u64> = seen.after_bad.iter().map(|p| p.seq).collect();
    seqs.dedup();
    assert_eq!(seqs, [BAD - 1, BAD], "{bad:?}: commands answered badly");
    let u = seen.after_bad[0].values[0].to_bits();
    assert!(seen.after_bad.iter().all(|p| p.values[0].to_bits() == u), "the rejected sample held the last command");
    assert!(seen.last_good.is_some());
    assert_eq!(t["safe_command_acknowledged"], true);
    // The summary: no window metric, where it stopped.
    assert!(stdout.contains("metrics: none (the run stopped at t = 2.550 s"), "{stdout}");
    assert!(!stdout.contains("N/A"), "{stdout}");
    assert!(r["metrics"]["windowed"].is_null());
}

#[test]
fn a_rig_answering_nan_infinity_out_of_range_or_replays_gets_the_safe_command_after_two_samples() {
    let cases = [
        (Bad::Value(f64::NAN), "non-finite", "y[0] = NaN"),
        (Bad::Value(f64::INFINITY), "non-finite", "y[0] = inf"),
        (Bad::Value(f64::NEG_INFINITY), "non-finite", "y[0] = -inf"),
        (Bad::Value(7.0), "out of range", "y[0] = 7 out of the rig's range [0, 5]"),
        (Bad::Replay, "sequence from the past", "seq 41 after seq 49"),
    ];
    // In parallel: each case is a 2.5 s run at T = 50 ms.
    let handles: Vec<_> =
        cases.into_iter().map(|(b, r, v)| std::thread::spawn(move || bad_rig_case(b, r, v))).collect();
    let failed: Vec<_> = handles.into_iter().map(|h| h.join()).filter(Result::is_err).collect();
    assert!(failed.is_empty(), "{} of 5 cases failed (their messages above)", failed.len());
}

#[test]
fn rt_started_before_its_rig_waits_for_it_and_completes() {
    let port = free_port();
    let (listen, url) = (format!("127.0.0.1:{port}"), format!("udp://127.0.0.1:{port}"));
    let out = tmp("early");
    // At the scenario's own 1 kHz (the pid is designed for it); `skip` keeps
    // the trajectory whatever the machine's load, with a budget that a
    // loaded machine does not exhaust.
    let mut args = vec!["rt", "maglev-sine-1hz", "--controller", "pid", "--rig", &url, "--duration", "1"];
    args.extend(["--on-overrun", "skip", "--max-misses", "999", "--no-rt-priority", "--fail-on-fault"]);
    args.extend(["--out", out.to_str().unwrap()]);
    let rt = spawn(&args);
    std::thread::sleep(Duration::from_millis(500));
    let rig = spawn(&["rig", "maglev-sine-1hz", "--listen", &listen, "--once", "--no-rt-priority"]);
    let o = wait(rt, "rt");
    let r = wait(rig, "rig");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}\n{}", String::from_utf8_lossy(&o.stdout));
    assert!(stderr.contains(&format!("rt: waiting up to 5 s for a rig to answer HELLO at {url}")), "{stderr}");
    assert_eq!(stderr.matches("waiting").count(), 1, "one line: {stderr}");
    let j = read_json(&out.join("result.json"));
    assert_eq!(j["status"], "ok", "{}", j["fault"]);
    assert_eq!(j["metrics"]["timing"]["samples"], 1000);
    assert!(r.status.success(), "the rig ends with its one session: {}", String::from_utf8_lossy(&r.stderr));
}

/// The trace rows as strings (shortest round-trip formatting: equal strings, equal bits).
fn csv(p: &Path) -> Vec<String> {
    std::fs::read_to_string(p).unwrap().lines().map(str::to_string).collect()
}

#[test]
fn a_run_shorter_than_the_metric_windows_reports_timing_with_the_windowed_metrics_null_and_the_reason() {
    // Each scenario shortened (so the offline run to compare with is quick),
    // still longer than 0.3 s and refusing sim.duration_s = 0.3.
    let xy = ["--set", "reference.circle.turns=0.07", "--set", "sim.duration_s=1"];
    let maglev = ["--set", "reference.sine.lead_s=0.1", "--set", "metrics.settle_s=0.1", "--set", "sim.duration_s=2"];
    for (scenario, controller, set, needle) in [
        ("xy-circle", "rrnn-smc", &xy[..], "must cover the reference"),
        ("maglev-sine-1hz", "rbf-pid", &maglev[..], "whole sine period"),
    ] {
        let dir = tmp(&format!("short-{scenario}"));
        let (rt, off) = (dir.join("rt"), dir.join("off"));
        let args = ["rt", scenario, "--controller", controller, "--rig", "sim", "--duration", "0.3"];
        let more = ["--on-overrun", "skip", "--max-misses", "999", "--no-rt-priority", "--out", rt.to_str().unwrap()];
        let o = wait(spawn(&[&args[..], set, &more[..]].concat()), "rt");
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(o.status.success(), "{scenario}: {}", String::from_utf8_lossy(&o.stderr));
        let r = read_json(&rt.join("result.json"));
        let m = &r["metrics"];
        assert_eq!(r["status"], "ok", "{scenario}");
        assert!(m["windowed"].is_null(), "{scenario}: {m}");
        let why = m["windowed_reason"].as_str().unwrap();
        assert!(why.starts_with("the run stopped at t = 0.300 s as asked; --duration 0.3 s:"), "{why}");
        assert!(why.contains(needle) && why.contains("sim.duration_s"), "{why}");
        let full = if scenario == "xy-circle" { "1.000" } else { "2.000" };
        assert!(why.ends_with(&format!("the metric windows need the whole {full} s run (sim.duration_s)")), "{why}");
        assert_eq!(m["stopped_at_s"], 0.3);
        assert_eq!(m["timing"]["samples"], 300);
        assert!(m["timing"]["compute_us"]["count"].as_u64().unwrap() > 0, "timing measured");
        assert!(stdout.contains("metrics: none (the run stopped at t = 0.300 s as asked"), "{stdout}");
        // The 300 samples are the offline run's first 300 (skip keeps the trajectory).
        let run = ["run", scenario, "--controller", controller, "--out", off.to_str().unwrap()];
        assert!(wait(spawn(&[&run[..], set].concat()), "run").status.success());
        let (a, b) = (csv(&rt.join("trace.csv")), csv(&off.join("trace.csv")));
        let width = b[0].split(',').count();
        let cut = |l: &String| l.split(',').take(width).collect::<Vec<_>>().join(",");
        assert_eq!(a.len(), 301, "{scenario}: header + 300 rows");
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(cut(x), *y, "{scenario}: row {i}");
        }
    }
}

/// Sends `sig` to `child` (a process this test started), by its id.
fn signal(child: &Child, sig: libc::c_int) {
    let pid = libc::pid_t::try_from(child.id()).expect("a pid");
    assert!(pid > 1);
    // SAFETY: kill with a positive pid signals that one process.
    assert_eq!(unsafe { libc::kill(pid, sig) }, 0, "kill({pid}, {sig})");
}

fn exit_code(s: ExitStatus) -> Option<i32> {
    s.code()
}

#[test]
fn the_rig_exits_130_on_sigint_and_sigterm_after_writing_the_safe_command() {
    for sig in [libc::SIGINT, libc::SIGTERM] {
        let mut rig = spawn(&["rig", "maglev-sine-1hz", "--listen", "127.0.0.1:0", "--no-rt-priority"]);
        let mut line = String::new();
        BufReader::new(rig.stdout.take().unwrap()).read_line(&mut line).unwrap();
        assert!(line.contains("listening on udp://127.0.0.1:"), "{line}");
        signal(&rig, sig);
        let o = wait(rig, "rig");
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(exit_code(o.status), Some(130), "{sig}: {stderr}");
        assert!(stderr.contains("rig: interrupted"), "{stderr}");
    }
}

#[test]
fn rt_interrupted_writes_the_safe_command_and_its_outputs_then_exits_130() {
    let out = tmp("interrupted");
    let rt = spawn(&[
        "rt",
        "maglev-sine-1hz",
        "--controller",
        "pid",
        "--rig",
        "sim",
        "--on-overrun",
        "skip",
        // No timing may end the run before the signal, however loaded the machine.
        "--max-misses",
        "999",
        "--no-rt-priority",
        "--out",
        out.to_str().unwrap(),
    ]);
    // The run lasts 8 s; interrupt it once it has started (the trace shows
    // where it stopped, whenever that was).
    std::thread::sleep(Duration::from_millis(1500));
    signal(&rt, libc::SIGINT);
    let o = wait(rt, "rt");
    assert_eq!(o.status.code(), Some(130), "{}", String::from_utf8_lossy(&o.stdout));
    let r = read_json(&out.join("result.json"));
    assert!(r["fault"].as_str().unwrap().starts_with("interrupted at t = "), "{}", r["fault"]);
    assert_eq!(r["metrics"]["timing"]["safe_command_sent"], true);
    assert!(r["metrics"]["windowed"].is_null());
}
