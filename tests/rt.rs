//! `neuroctl rt` and `neuroctl rig` as a lab would run them: two processes
//! over loopback UDP at 1 kHz. Behaviour only, no timing assertions: when
//! this shared machine makes the loop miss a deadline, the test says so and
//! checks what the miss leaves to check (the trajectory up to the miss).

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use neuroctl_rt::protocol::{code, decode, encode, Kind, Packet, SIZE};

const BIN: &str = env!("CARGO_BIN_EXE_neuroctl");

fn neuroctl(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("runs")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("neuroctl-rt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn read_json(p: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

/// A `neuroctl rig` process on a free loopback port, killed when dropped.
struct Rig {
    child: Child,
    addr: String,
}

impl Rig {
    fn start(scenario: &str, extra: &[&str]) -> Self {
        let mut child = Command::new(BIN)
            .args(["rig", scenario, "--listen", "127.0.0.1:0"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the rig starts");
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let addr = line.trim().rsplit("udp://").next().unwrap().to_string();
        assert!(addr.starts_with("127.0.0.1:"), "{line}");
        Self { child, addr }
    }

    fn url(&self) -> String {
        format!("udp://{}", self.addr)
    }
}

impl Drop for Rig {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The CSV rows (header first) as strings: the shortest round-trip
/// formatting, so equal strings are equal bits.
fn csv(p: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(p).unwrap().lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

/// The first sample whose row differs in the offline columns.
fn first_difference(rt: &[Vec<String>], off: &[Vec<String>]) -> usize {
    let n = off[0].len();
    assert_eq!(rt[0][..n], off[0][..], "the real-time trace starts with the offline columns");
    (1..rt.len().min(off.len())).find(|&i| rt[i][..n] != off[i][..]).unwrap_or(rt.len().min(off.len())) - 1
}

/// "(sample N)" at the end of a fault message.
fn fault_sample(fault: &str) -> usize {
    fault.rsplit("(sample ").next().unwrap().trim_end_matches(')').parse().unwrap()
}

fn without_timing(mut m: serde_json::Value) -> serde_json::Value {
    m.as_object_mut().unwrap().remove("timing");
    m
}

/// Runs `rt` and the offline `run` of the same scenario and compares them:
/// equal bit for bit when no deadline was missed, up to the miss otherwise.
/// Under `skip` a missed deadline does not change the trajectory (every rig
/// sample is a controller sample): it must equal the offline one in full,
/// unless the rig stopped answering.
fn compare_with_offline(name: &str, scenario: &str, controller: &str, rig: &str, duration: &str, set: &[&str]) {
    compare_with_offline_under(name, scenario, controller, rig, duration, set, "halt")
}

fn compare_with_offline_under(
    name: &str,
    scenario: &str,
    controller: &str,
    rig: &str,
    duration: &str,
    set: &[&str],
    policy: &str,
) {
    let dir = tmp(name);
    let (rt_dir, off_dir) = (dir.join("rt"), dir.join("off"));
    let mut args = vec!["rt", scenario, "--controller", controller, "--rig", rig, "--duration", duration];
    args.extend(["--on-overrun", policy]);
    args.extend_from_slice(set);
    args.extend(["--out", rt_dir.to_str().unwrap()]);
    let o = neuroctl(&args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let d = format!("sim.duration_s={duration}");
    let mut args = vec!["run", scenario, "--controller", controller, "--set", &d];
    args.extend_from_slice(set);
    args.extend(["--out", off_dir.to_str().unwrap()]);
    assert!(neuroctl(&args).status.success());
    let (rt, off) = (csv(&rt_dir.join("trace.csv")), csv(&off_dir.join("trace.csv")));
    let (r, offline) = (read_json(&rt_dir.join("result.json")), read_json(&off_dir.join("result.json")));
    let timing = &r["metrics"]["timing"];
    assert!(rt_dir.join("figures/timing.png").exists());
    assert_eq!(offline["status"], "ok");
    if r["status"] == "ok" {
        if policy == "halt" {
            assert_eq!(timing["deadline_misses"], 0);
        }
        assert_eq!(rt.len(), off.len());
        assert_eq!(first_difference(&rt, &off), off.len() - 1, "every row equals the offline run's");
        assert_eq!(without_timing(r["metrics"].clone()), offline["metrics"]);
        println!(
            "{name}: {} deadlines missed under {policy}; {} samples equal the offline run bit for bit",
            timing["deadline_misses"],
            off.len() - 1
        );
    } else if policy == "skip" {
        let fault = r["fault"].as_str().unwrap();
        assert!(fault.starts_with("rig stopped answering"), "{fault}");
        println!("{name}: NOTE this machine stalled the rig for two samples ({fault}); comparing up to it");
        assert!(first_difference(&rt, &off) >= rt.len() - 2, "every sample before the end equals the offline run's");
    } else {
        let fault = r["fault"].as_str().unwrap();
        assert!(fault.starts_with("deadline missed at t = "), "{fault}");
        let k = fault_sample(fault);
        println!(
            "{name}: NOTE this machine missed a deadline at sample {k} ({fault}); comparing the {k} samples before it"
        );
        assert_eq!(rt.len() - 1, k + 1, "the run ends with the sample that missed");
        assert!(first_difference(&rt, &off) >= k, "the samples before the miss equal the offline run's");
    }
    assert_eq!(timing["safe_command_sent"], true);
}

#[test]
fn a_5_s_loopback_run_at_1_khz_equals_the_offline_run_bit_for_bit() {
    let rig = Rig::start("maglev-sine-1hz", &[]);
    compare_with_offline("loopback", "maglev-sine-1hz", "rbf-pid", &rig.url(), "5", &[]);
    // The same rig process, a second session, missed deadlines skipped.
    compare_with_offline_under("loopback-skip", "maglev-sine-1hz", "rbf-pid", &rig.url(), "5", &[], "skip");
}

#[test]
fn the_x_y_table_over_loopback_and_the_in_process_rig_equal_the_offline_run() {
    let rig = Rig::start("xy-circle", &[]);
    // One second: the circle cut to end inside it (a run covers its reference).
    let cut = ["--set", "reference.circle.turns=0.07"];
    compare_with_offline("xy-loopback", "xy-circle", "rrnn-smc", &rig.url(), "1", &cut);
    let short = ["--set", "reference.sine.lead_s=0.1", "--set", "metrics.settle_s=0.1"];
    compare_with_offline("sim", "maglev-sine-10hz", "pid", "sim", "1", &short);
}

#[test]
fn a_rig_killed_mid_run_ends_the_loop_within_two_samples_and_20_ms_with_a_fault_and_the_safe_command() {
    let mut rig = Rig::start("maglev-sine-1hz", &[]);
    let out = tmp("killed");
    let mut rt = Command::new(BIN)
        .args(["rt", "maglev-sine-1hz", "--controller", "rbf-pid", "--rig", &rig.url(), "--duration", "5"])
        .args(["--on-overrun", "hold", "--out", out.to_str().unwrap()])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    let running = rt.try_wait().unwrap().is_none();
    rig.child.kill().unwrap();
    assert!(rt.wait().unwrap().success());
    let r = read_json(&out.join("result.json"));
    let t = &r["metrics"]["timing"];
    assert_eq!(r["status"], "fault");
    let fault = r["fault"].as_str().unwrap();
    if !running {
        println!("NOTE: the run ended before the kill ({fault}); its end is checked the same way");
    }
    let (at, last) = (fault_sample(fault), t["last_measurement_sample"].as_u64().unwrap() as usize);
    // "Connection refused" once the kernel has closed the rig's socket, or
    // 2 samples and 20 ms of silence before (a dying process on a loaded
    // machine answers nothing for a few samples first): at T = 1 ms about
    // 22 samples, and two of margin.
    let bound = 2 + neuroctl_rt::runner::SILENCE_NS as usize / 1_000_000 + 2;
    assert!(at <= last + bound, "fault at sample {at}, last measurement at sample {last}: {fault}");
    assert!(at < 5000);
    assert_eq!(t["safe_command"], serde_json::json!([0.0]));
    assert_eq!(t["safe_command_sent"], true);
    println!("killed rig: {fault}; last measurement at sample {last}");
}

fn send(sock: &UdpSocket, p: &Packet, to: std::net::SocketAddr) {
    let mut b = [0u8; SIZE];
    encode(p, &mut b);
    sock.send_to(&b, to).unwrap();
}

#[test]
fn a_rig_that_goes_silent_gets_the_safe_command_within_two_samples_and_20_ms() {
    // A fake rig that answers 300 samples, then reads and never answers.
    const ANSWERED: u64 = 299; // commands 0..=298 answered
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    fake.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    let addr = fake.local_addr().unwrap();
    let h = std::thread::spawn(move || {
        let mut b = [0u8; SIZE + 1];
        let mut after = Vec::new();
        loop {
            let (n, from) = fake.recv_from(&mut b).expect("the controller keeps sending until STOP");
            let p = decode(&b[..n]).expect("the controller sends well-formed packets");
            match p.kind {
                Kind::Hello => {
                    let hello = Packet { code: 2, ..Packet::new(Kind::Hello, 0) }.with_values(&[1e-3, 1.0, 1.0, 3.0]);
                    send(&fake, &hello, from);
                }
                Kind::Start => send(&fake, &Packet::new(Kind::Measurement, 0).with_values(&[2.5]), from),
                Kind::Command if p.seq < ANSWERED => {
                    let mut m = Packet::new(Kind::Measurement, p.seq + 1).with_values(&[2.5]);
                    m.actuated[0] = p.values[0];
                    send(&fake, &m, from);
                }
                Kind::Command => after.push(p),
                Kind::Stop => return (p, after),
                _ => panic!("unexpected {p:?}"),
            }
        }
    });
    let out = tmp("silent");
    let url = format!("udp://{addr}");
    let o = neuroctl(&[
        "rt",
        "maglev-sine-10hz",
        "--controller",
        "pid",
        "--rig",
        &url,
        "--duration",
        "1",
        "--set",
        "reference.sine.lead_s=0.1",
        "--set",
        "metrics.settle_s=0.1",
        "--on-overrun",
        "hold",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (stop, after) = h.join().unwrap();
    assert_eq!(stop.channel_values(), &[0.0], "the safe command: 0 V");
    let r = read_json(&out.join("result.json"));
    let fault = r["fault"].as_str().unwrap();
    let last = r["metrics"]["timing"]["last_measurement_sample"].as_u64().unwrap();
    assert!(last <= ANSWERED);
    // 2 samples and 20 ms of silence (neuroctl_rt::runner::SILENCE_NS): at
    // T = 1 ms about 21 samples, and two of margin.
    let bound = 2 + neuroctl_rt::runner::SILENCE_NS / 1_000_000 + 2;
    assert!(stop.seq <= last + bound, "STOP at sample {}, last measurement at sample {last}", stop.seq);
    assert!(after.len() as u64 <= bound, "{} commands after the rig went silent", after.len());
    for w in after.windows(2) {
        assert_eq!(w[0].values[0].to_bits(), w[1].values[0].to_bits(), "hold writes the last command again");
    }
    if last == ANSWERED {
        assert!(fault.starts_with("rig stopped answering"), "{fault}");
    } else {
        println!("NOTE: this machine stalled the loop before the rig went silent: {fault}");
    }
}

#[test]
fn the_rig_process_rejects_malformed_packets_without_a_panic_and_serves_on() {
    let mut rig = Rig::start("maglev-sine-1hz", &["--once"]);
    let to: std::net::SocketAddr = rig.addr.parse().unwrap();
    let c = UdpSocket::bind("127.0.0.1:0").unwrap();
    c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let recv = || {
        let mut b = [0u8; SIZE + 1];
        let n = c.recv(&mut b).unwrap();
        decode(&b[..n]).unwrap()
    };
    let mut good = [0u8; SIZE];
    encode(&Packet::new(Kind::Hello, 0), &mut good);
    let mut bad_magic = good;
    bad_magic[0] = b'X';
    let mut bad_version = good;
    bad_version[4] = 7;
    let mut nan = [0u8; SIZE];
    encode(&Packet::new(Kind::Command, 0).with_values(&[f64::INFINITY]), &mut nan);
    for (bytes, want) in [
        (&b"hello"[..], code::SIZE),
        (&bad_magic[..], code::MAGIC),
        (&bad_version[..], code::VERSION),
        (&nan[..], code::NON_FINITE),
    ] {
        c.send_to(bytes, to).unwrap();
        let p = recv();
        assert_eq!((p.kind, p.code), (Kind::Error, want), "{}", p.text());
    }
    // Then a whole session.
    send(&c, &Packet::new(Kind::Hello, 0), to);
    assert_eq!(recv().kind, Kind::Hello);
    send(&c, &Packet::new(Kind::Start, 0), to);
    assert_eq!(recv().seq, 0);
    send(&c, &Packet::new(Kind::Command, 0).with_values(&[3.0]), to);
    assert_eq!(recv().seq, 1);
    send(&c, &Packet::new(Kind::Stop, 1).with_values(&[0.0]), to);
    assert_eq!(recv().kind, Kind::Stop);
    let status = rig.child.wait().unwrap();
    assert!(status.success(), "the rig exits cleanly after its session: {status}");
    let mut err = String::new();
    std::io::Read::read_to_string(&mut rig.child.stderr.take().unwrap(), &mut err).unwrap();
    assert!(err.contains("4 malformed packets rejected"), "{err}");
}

#[test]
fn bad_rt_and_rig_arguments_are_one_line_errors_with_exit_code_2() {
    for (args, needle) in [
        (&["rt", "maglev-sine-1hz", "--rig", "tcp://127.0.0.1:1"][..], "--rig must be"),
        (&["rt", "maglev-sine-1hz", "--rig", "udp://nohost"][..], "needs a host and a port"),
        (&["rt", "maglev-sine-1hz", "--rig", "sim", "--controller", "rrnn-smc"][..], "unknown controller"),
        (&["rt", "maglev-sine-1hz", "--rig", "sim", "--duration", "0.0001"][..], "shorter than one sample period"),
        (&["rt", "maglev-sine-1hz", "--rig", "sim", "--duration", "1e9"][..], "sim.duration_s"),
        (&["rt", "maglev-sine-1hz", "--rig", "sim", "--max-misses", "3"][..], "--max-misses applies to"),
        (&["rt", "maglev-sine-1hz", "--rig", "sim", "--on-overrun", "hold", "--max-misses", "1001"][..], "at most"),
        (&["rt", "maglev-sine-1hz", "--rig", "sim", "--max-rejects", "0"][..], "--max-rejects 0"),
        (&["rt", "maglev-sine-1hz", "--rig", "sim", "--connect-timeout", "0"][..], "--connect-timeout"),
        (
            &["rig", "maglev-sine-1hz", "--listen", "not-an-address"][..],
            "--listen not-an-address: needs a host and a port",
        ),
        (&["rig", "no-such-scenario", "--listen", "127.0.0.1:0"][..], "no-such-scenario"),
    ] {
        let o = neuroctl(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}
