//! The UDP rig protocol end to end, in one process: a rig server thread and
//! the client; malformed, stale and out-of-sequence packets; a vanished rig;
//! the server's watchdog.

mod common;

use std::net::UdpSocket;
use std::sync::atomic::AtomicBool;
use std::thread::JoinHandle;
use std::time::Duration;

use common::{equal_rows, offline, scenario, unpaced};
use neuroctl_rt::os::now_ns;
use neuroctl_rt::protocol::{code, decode, encode, Kind, Packet, SIZE};
use neuroctl_rt::realtime::run_with_rig;
use neuroctl_rt::rig::{RigError, RigIo};
use neuroctl_rt::server::{serve, ServeOptions, ServeStats};
use neuroctl_rt::sim_rig::SimRig;
use neuroctl_rt::udp::UdpRig;
use neuroctl_rt::{systems, Policy};
use neuroctl_sim::trace::Status;
use neuroctl_sim::Scenario;

const SCENARIO: &str = "maglev-sine-10hz";
const CONTROLLER: &str = "rbf-pid";
static NEVER: AtomicBool = AtomicBool::new(false);

/// A rig server on a free loopback port, for one session; returns its
/// address and the thread (with the stats and the rig at the end).
fn server(s: &Scenario, watchdog_ms: u64) -> (String, JoinHandle<(ServeStats, SimRig)>) {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap().to_string();
    let mut rig = SimRig::new(s).unwrap();
    let opts = ServeOptions { scenario: s.name().into(), safe: [0.0; 4], watchdog_ms, once: true };
    let h = std::thread::spawn(move || {
        let stats = serve(&sock, &mut rig, &opts, &NEVER, &mut |_| {}).unwrap();
        (stats, rig)
    });
    (addr, h)
}

fn client_info(s: &Scenario) -> neuroctl_rt::rig::RigInfo {
    systems::info(neuroctl_rt::protocol::SystemId::Maglev, s.sim().dt_s).unwrap()
}

fn send(sock: &UdpSocket, p: &Packet) {
    let mut b = [0u8; SIZE];
    encode(p, &mut b);
    sock.send(&b).unwrap();
}

fn recv(sock: &UdpSocket) -> Packet {
    let mut b = [0u8; SIZE + 1];
    let n = sock.recv(&mut b).expect("a reply");
    decode(&b[..n]).expect("a well-formed reply")
}

fn peer(addr: &str) -> UdpSocket {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    sock.connect(addr).unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    sock
}

#[test]
fn over_udp_the_loop_computes_the_offline_trajectory_and_the_rig_gets_the_safe_command() {
    let s = scenario(SCENARIO, 1.0);
    let off = offline(&s, CONTROLLER);
    let (addr, h) = server(&s, 0);
    // The client expects no ranges; it takes the ones the rig declares.
    assert!(!client_info(&s).measurement_range[0].is_declared());
    let rig = UdpRig::connect(&addr, client_info(&s), s.name(), 5.0, &mut |_| {}).unwrap();
    assert_eq!(rig.rig_scenario(), s.name());
    let declared = systems::info_of(&s).unwrap();
    assert_eq!(rig.info().measurement_range[0], declared.measurement_range[0]);
    assert_eq!(rig.info().command_range[0], declared.command_range[0]);
    assert!(rig.info().measurement_range[0].is_declared());
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(false)).unwrap();
    assert_eq!(run.trace.status, Status::Ok);
    assert_eq!(equal_rows(&run.trace, &off), off.len());
    assert_eq!(run.result.metrics["timing"]["safe_command_acknowledged"], true);
    let (stats, rig) = h.join().unwrap();
    assert_eq!(stats.commands, off.len() as u64);
    assert_eq!((stats.sessions, stats.rejected, stats.refused), (1, 0, 0));
    assert_eq!(rig.stopped_with(), Some(&[0.0][..]));
}

#[test]
fn the_server_rejects_malformed_packets_with_a_counted_error_and_serves_on() {
    let s = scenario(SCENARIO, 1.0);
    let (addr, h) = server(&s, 0);
    let c = peer(&addr);
    let mut good = [0u8; SIZE];
    encode(&Packet::new(Kind::Hello, 0), &mut good);
    let mut malformed: Vec<(Vec<u8>, u32)> =
        vec![(good[..100].to_vec(), code::SIZE), (vec![], code::SIZE), ([&good[..], &[0u8]].concat(), code::SIZE)];
    for (at, byte, c) in [(0, b'Z', code::MAGIC), (4, 9, code::VERSION), (6, 77, code::KIND), (7, 200, code::CHANNELS)]
    {
        let mut b = good;
        b[at] = byte;
        malformed.push((b.to_vec(), c));
    }
    let mut nan = [0u8; SIZE];
    encode(&Packet::new(Kind::Command, 0).with_values(&[f64::NAN]), &mut nan);
    malformed.push((nan.to_vec(), code::NON_FINITE));
    for (bytes, want) in &malformed {
        c.send(bytes).unwrap();
        let p = recv(&c);
        assert_eq!((p.kind, p.code), (Kind::Error, *want), "{}", p.text());
    }
    // Well-formed but refused: a command before START, a measurement.
    send(&c, &Packet::new(Kind::Command, 0).with_values(&[3.0]));
    assert_eq!(recv(&c).code, code::NOT_STARTED);
    send(&c, &Packet::new(Kind::Measurement, 0).with_values(&[3.0]));
    assert_eq!(recv(&c).code, code::KIND);
    // It still serves: hello, start, commands.
    send(&c, &Packet::new(Kind::Hello, 0));
    let hello = recv(&c);
    assert_eq!((hello.kind, hello.code, hello.text()), (Kind::Hello, 2, s.name()));
    assert_eq!(hello.channel_values(), &[s.sim().dt_s, 1.0, 1.0, 3.0]);
    send(&c, &Packet::new(Kind::Start, 0));
    let m0 = recv(&c);
    assert_eq!((m0.kind, m0.seq), (Kind::Measurement, 0));
    send(&c, &Packet::new(Kind::Command, 0).with_values(&[3.0]));
    let m1 = recv(&c);
    assert_eq!((m1.kind, m1.seq), (Kind::Measurement, 1));
    assert!(m1.actuated[0].is_finite());
    // A repeat is answered with the same reply, not applied again.
    send(&c, &Packet::new(Kind::Command, 0).with_values(&[3.0]));
    let again = recv(&c);
    assert_eq!((again.seq, again.values[0].to_bits()), (1, m1.values[0].to_bits()));
    send(&c, &Packet::new(Kind::Command, 1).with_values(&[3.0, 1.0]));
    assert_eq!(recv(&c).code, code::CHANNELS);
    send(&c, &Packet::new(Kind::Command, 1).with_values(&[3.0]));
    assert_eq!(recv(&c).seq, 2);
    send(&c, &Packet::new(Kind::Command, 0).with_values(&[3.0]));
    assert_eq!(recv(&c).code, code::SEQUENCE);
    // Another controller is refused while the session runs.
    let other = peer(&addr);
    send(&other, &Packet::new(Kind::Start, 0));
    assert_eq!(recv(&other).code, code::BUSY);
    send(&c, &Packet::new(Kind::Stop, 0).with_values(&[0.0]));
    assert_eq!(recv(&c).kind, Kind::Stop);
    let (stats, rig) = h.join().unwrap();
    assert_eq!(stats.rejected, malformed.len() as u64);
    assert_eq!(stats.refused, 5);
    assert_eq!((stats.commands, stats.duplicates), (2, 1));
    assert_eq!(rig.stopped_with(), Some(&[0.0][..]));
}

#[test]
fn the_client_drops_malformed_and_stale_replies_and_counts_them() {
    let s = scenario(SCENARIO, 1.0);
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    fake.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let addr = fake.local_addr().unwrap().to_string();
    let dt = s.sim().dt_s;
    let h = std::thread::spawn(move || {
        let mut b = [0u8; SIZE + 1];
        let mut out = [0u8; SIZE];
        let mut reply = |p: &Packet, to| {
            encode(p, &mut out);
            fake.send_to(&out, to).unwrap();
        };
        let (_, from) = fake.recv_from(&mut b).unwrap(); // hello
        reply(&Packet { code: 2, ..Packet::new(Kind::Hello, 0) }.with_values(&[dt, 1.0, 1.0, 3.0]), from);
        fake.recv_from(&mut b).unwrap(); // start
        reply(&Packet::new(Kind::Measurement, 0).with_values(&[2.0]), from);
        fake.recv_from(&mut b).unwrap(); // command 0
        fake.send_to(b"garbage", from).unwrap();
        reply(&Packet::new(Kind::Measurement, 0).with_values(&[2.0]), from); // stale
        reply(&Packet::new(Kind::Measurement, 1).with_values(&[2.0, 1.0]), from); // wrong channels
        reply(&Packet::new(Kind::Measurement, 1).with_values(&[2.5]), from);
    });
    let mut rig = UdpRig::connect(&addr, client_info(&s), s.name(), 5.0, &mut |_| {}).unwrap();
    assert_eq!(rig.start().unwrap().measurement[0], 2.0);
    rig.write(0, &[3.0]).unwrap();
    let r = rig.read(1, now_ns() + 5_000_000_000).unwrap();
    assert_eq!((r.sample, r.measurement[0]), (1, 2.5));
    let c = rig.counters();
    assert_eq!((c.stale, c.rejected), (1, 2));
    // Nothing more comes: a timeout at the deadline, not a hang.
    assert_eq!(rig.read(2, now_ns() + 20_000_000), Err(RigError::Timeout));
    h.join().unwrap();
}

#[test]
fn a_rig_process_that_is_gone_is_unreachable_at_once() {
    let s = scenario(SCENARIO, 1.0);
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = fake.local_addr().unwrap().to_string();
    let dt = s.sim().dt_s;
    let h = std::thread::spawn(move || {
        let mut b = [0u8; SIZE + 1];
        let mut out = [0u8; SIZE];
        let (_, from) = fake.recv_from(&mut b).unwrap();
        encode(&Packet { code: 2, ..Packet::new(Kind::Hello, 0) }.with_values(&[dt, 1.0, 1.0, 3.0]), &mut out);
        fake.send_to(&out, from).unwrap();
        drop(fake); // the rig process exits
    });
    let mut rig = UdpRig::connect(&addr, client_info(&s), s.name(), 5.0, &mut |_| {}).unwrap();
    h.join().unwrap();
    rig.write(0, &[3.0]).unwrap();
    let e = rig.read(1, now_ns() + 5_000_000_000).unwrap_err();
    assert!(matches!(e, RigError::Unreachable(_)), "{e:?}");
}

#[test]
fn the_watchdog_writes_the_safe_command_when_the_controller_goes_silent() {
    let s = scenario(SCENARIO, 1.0);
    let (addr, h) = server(&s, 50);
    let mut rig = UdpRig::connect(&addr, client_info(&s), s.name(), 5.0, &mut |_| {}).unwrap();
    rig.start().unwrap();
    rig.write(0, &[3.0]).unwrap();
    rig.read(1, now_ns() + 5_000_000_000).unwrap();
    // Silence: the server ends the session on its own.
    let (stats, rig) = h.join().unwrap();
    assert_eq!(stats.watchdog, 1);
    assert_eq!(rig.stopped_with(), Some(&[0.0][..]));
}

#[test]
fn a_rig_of_another_system_is_refused_at_hello() {
    let xy = scenario("xy-circle", 1.0);
    let (addr, h) = server(&xy, 0);
    let s = scenario(SCENARIO, 1.0);
    let e = UdpRig::connect(&addr, client_info(&s), s.name(), 5.0, &mut |_| {}).unwrap_err();
    assert!(e.contains("xy-table rig") && e.contains("maglev rig"), "{e}");
    // End the server's session-less run: a session, then a stop.
    let c = peer(&addr);
    send(&c, &Packet::new(Kind::Hello, 0));
    recv(&c);
    send(&c, &Packet::new(Kind::Start, 0));
    recv(&c);
    send(&c, &Packet::new(Kind::Stop, 0).with_values(&[0.0, 0.0]));
    recv(&c);
    h.join().unwrap();
}

#[test]
fn only_the_session_peer_that_said_hello_can_start_command_or_stop_the_rig() {
    let s = scenario(SCENARIO, 1.0);
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = sock.local_addr().unwrap().to_string();
    let mut served = SimRig::new(&s).unwrap();
    let opts = ServeOptions { scenario: s.name().into(), safe: [0.0; 4], watchdog_ms: 0, once: false };
    static STOP: AtomicBool = AtomicBool::new(false);
    let h = std::thread::spawn(move || {
        let stats = serve(&sock, &mut served, &opts, &STOP, &mut |_| {}).unwrap();
        (stats, served)
    });
    let (c, intruder) = (peer(&addr), peer(&addr));
    // Outside a session: STOP with 10 V, a command, START without HELLO.
    send(&intruder, &Packet::new(Kind::Stop, 0).with_values(&[10.0]));
    assert_eq!(recv(&intruder).code, code::NOT_STARTED);
    send(&intruder, &Packet::new(Kind::Command, 0).with_values(&[10.0]));
    assert_eq!(recv(&intruder).code, code::NOT_STARTED);
    send(&intruder, &Packet::new(Kind::Start, 0));
    assert_eq!(recv(&intruder).code, code::NO_HELLO);
    // The controller's session.
    send(&c, &Packet::new(Kind::Hello, 0));
    assert_eq!(recv(&c).kind, Kind::Hello);
    send(&c, &Packet::new(Kind::Start, 0));
    assert_eq!(recv(&c).seq, 0);
    send(&c, &Packet::new(Kind::Command, 0).with_values(&[3.0]));
    let m1 = recv(&c);
    assert_eq!(m1.seq, 1);
    // During it, the intruder (even after its own HELLO) changes nothing.
    send(&intruder, &Packet::new(Kind::Hello, 0));
    assert_eq!(recv(&intruder).kind, Kind::Hello, "anyone may ask what the rig is");
    for p in [
        Packet::new(Kind::Command, 1).with_values(&[10.0]),
        Packet::new(Kind::Stop, 1).with_values(&[10.0]),
        Packet::new(Kind::Start, 0),
    ] {
        send(&intruder, &p);
        assert_eq!(recv(&intruder).code, code::BUSY, "{:?}", p.kind);
    }
    // The controller's next sample: the rig held the controller's 3 V.
    send(&c, &Packet::new(Kind::Command, 1).with_values(&[3.0]));
    let m2 = recv(&c);
    assert_eq!((m2.seq, m2.actuated[0]), (2, m1.actuated[0]), "the DAC wrote the controller's command");
    // Out of the DAC's 0 … 10 V: refused, counted, not applied.
    send(&c, &Packet::new(Kind::Command, 2).with_values(&[12.0]));
    let e = recv(&c);
    assert_eq!((e.kind, e.code), (Kind::Error, code::RANGE), "{}", e.text());
    assert!(e.text().contains("u[0] = 12") && e.text().contains("[0, 10]"), "{}", e.text());
    send(&c, &Packet::new(Kind::Command, 2).with_values(&[3.0]));
    assert_eq!(recv(&c).seq, 3, "sample 2 had not run");
    // A STOP with an out-of-range safe command: the rig's own is written.
    send(&c, &Packet::new(Kind::Stop, 3).with_values(&[-5.0]));
    assert_eq!(recv(&c).code, code::RANGE);
    // After the session: the intruder's STOP and commands are refused again.
    send(&intruder, &Packet::new(Kind::Stop, 0).with_values(&[10.0]));
    assert_eq!(recv(&intruder).code, code::NOT_STARTED);
    send(&intruder, &Packet::new(Kind::Command, 3).with_values(&[10.0]));
    assert_eq!(recv(&intruder).code, code::NOT_STARTED);
    STOP.store(true, std::sync::atomic::Ordering::Relaxed);
    let (stats, rig) = h.join().unwrap();
    assert_eq!(rig.stopped_with(), Some(&[0.0][..]), "the held command is the safe 0 V, never the intruder's 10 V");
    assert_eq!(rig.held_command(), &[0.0]);
    assert_eq!((stats.sessions, stats.commands, stats.out_of_range), (1, 3, 2));
    assert_eq!(stats.refused, 9, "3 outside, 3 during, 1 out of range, 2 after");
}

#[test]
fn a_replayed_measurement_is_rejected_at_once_and_an_exact_repeat_is_only_stale() {
    let s = scenario(SCENARIO, 1.0);
    let fake = UdpSocket::bind("127.0.0.1:0").unwrap();
    fake.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    let addr = fake.local_addr().unwrap().to_string();
    let dt = s.sim().dt_s;
    let h = std::thread::spawn(move || {
        let mut b = [0u8; SIZE + 1];
        let mut out = [0u8; SIZE];
        let mut reply = |p: &Packet, to| {
            encode(p, &mut out);
            fake.send_to(&out, to).unwrap();
        };
        let (_, from) = fake.recv_from(&mut b).unwrap(); // hello
        reply(&Packet { code: 2, ..Packet::new(Kind::Hello, 0) }.with_values(&[dt, 1.0, 1.0, 3.0]), from);
        fake.recv_from(&mut b).unwrap(); // start
        reply(&Packet::new(Kind::Measurement, 0).with_values(&[2.0]), from);
        for k in 0..3u64 {
            fake.recv_from(&mut b).unwrap(); // command k
            let m = Packet::new(Kind::Measurement, k + 1).with_values(&[2.0 + k as f64 * 0.1]);
            reply(&m, from);
            if k == 1 {
                reply(&m, from); // an exact repeat: stale
            }
        }
        fake.recv_from(&mut b).unwrap(); // command 3: answered with an old one
        reply(&Packet::new(Kind::Measurement, 1).with_values(&[2.0]), from);
        fake.recv_from(&mut b).unwrap(); // command 4: the last seq, other contents
        reply(&Packet::new(Kind::Measurement, 3).with_values(&[9.0]), from);
    });
    let mut rig = UdpRig::connect(&addr, client_info(&s), s.name(), 5.0, &mut |_| {}).unwrap();
    rig.start().unwrap();
    let deadline = || now_ns() + 5_000_000_000;
    for k in 0..3u64 {
        rig.write(k, &[3.0]).unwrap();
        assert_eq!(rig.read(k + 1, deadline()).unwrap().sample, k + 1);
    }
    rig.write(3, &[3.0]).unwrap();
    let RigError::Rejected(j) = rig.read(4, deadline()).unwrap_err() else { panic!("a replay is rejected") };
    assert_eq!((j.seq, j.rule), (1, neuroctl_rt::guard::Rule::Replayed { last: 3 }));
    assert!(j.to_string().contains("seq 1 after seq 3"), "{j}");
    rig.write(4, &[3.0]).unwrap();
    let RigError::Rejected(j) = rig.read(5, deadline()).unwrap_err() else { panic!("a changed repeat is rejected") };
    assert_eq!(j.seq, 3);
    let c = rig.counters();
    assert_eq!((c.stale, c.replayed), (1, 2));
    h.join().unwrap();
}

#[test]
fn the_client_waits_for_a_rig_that_binds_its_port_half_a_second_later() {
    let s = scenario(SCENARIO, 1.0);
    // A free port, released for the rig to bind later.
    let addr = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().to_string();
    let late = addr.clone();
    let s2 = s.clone();
    let h = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(500));
        let sock = UdpSocket::bind(&late).unwrap();
        let mut rig = SimRig::new(&s2).unwrap();
        let opts = ServeOptions { scenario: s2.name().into(), safe: [0.0; 4], watchdog_ms: 0, once: true };
        serve(&sock, &mut rig, &opts, &NEVER, &mut |_| {}).unwrap()
    });
    let mut said = Vec::new();
    let t0 = now_ns();
    let rig = UdpRig::connect(&addr, client_info(&s), s.name(), 10.0, &mut |l| said.push(l.to_string())).unwrap();
    assert!(now_ns() - t0 >= 400_000_000, "it did wait");
    assert_eq!(said.len(), 1, "one line: {said:?}");
    assert!(said[0].contains("waiting up to 10 s") && said[0].contains(&addr), "{}", said[0]);
    let run = run_with_rig(&s, CONTROLLER, Box::new(rig), &unpaced(Policy::Halt), &AtomicBool::new(false)).unwrap();
    assert_eq!(run.trace.status, Status::Ok);
    assert_eq!(h.join().unwrap().commands, run.trace.len() as u64);
    // And with nothing ever there, the timeout is the error.
    let gone = UdpSocket::bind("127.0.0.1:0").unwrap().local_addr().unwrap().to_string();
    let t0 = now_ns();
    let e = UdpRig::connect(&gone, client_info(&s), s.name(), 0.5, &mut |_| {}).unwrap_err();
    let waited = (now_ns() - t0) as f64 * 1e-9;
    assert!(e.contains("within 0.5 s") && e.contains("connection refused"), "{e}");
    assert!((0.45..5.0).contains(&waited), "waited {waited} s");
}
