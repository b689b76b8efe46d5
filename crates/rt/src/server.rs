//! The rig process (`neuroctl rig`): serves a [`RigIo`] (the simulated rig,
//! or a DAQ card's) over UDP, one measurement per command packet
//! ([`crate::protocol`]).
//!
//! One session at a time, with the controller (address and port) that said
//! HELLO and then START; HELLO is answered to anyone, START only to a peer
//! among the last [`HELLO_PEERS`] that said HELLO. COMMAND and STOP are
//! accepted only from the session's peer: no other program can change the
//! command the rig holds, during a session or outside one. A command
//! outside the rig's declared range ([`crate::rig::RigInfo::command_range`])
//! is refused and counted, and the rig does not step; a STOP whose safe
//! command is outside it gets the rig's own safe command instead. Every
//! malformed packet is counted and answered with an `ERROR` naming the
//! problem; nothing a sender does can make it panic. The watchdog writes
//! the safe command and ends the session when a running session gets no
//! packet for `watchdog_ms` (a controller that died cannot send STOP).

use std::io::ErrorKind;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::os::now_ns;
use crate::protocol::{code, decode, encode, hello_reply, Kind, Packet, CHANNELS, SIZE};
use crate::rig::{Reading, RigError, RigIo};

/// How the rig process runs.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// The scenario name announced in HELLO.
    pub scenario: String,
    /// The safe command the watchdog writes.
    pub safe: [f64; CHANNELS],
    /// End a running session after this long without a packet (0: never).
    pub watchdog_ms: u64,
    /// Return after the first session ends.
    pub once: bool,
}

/// What the rig process did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ServeStats {
    /// Sessions started.
    pub sessions: u64,
    /// Commands applied.
    pub commands: u64,
    /// Repeated commands answered again without applying them.
    pub duplicates: u64,
    /// Malformed packets rejected.
    pub rejected: u64,
    /// Well-formed packets refused (out of sequence, not started, busy, wrong kind or channels).
    pub refused: u64,
    /// Sessions ended by the watchdog.
    pub watchdog: u64,
    /// Commands and STOP safe commands outside the declared range, refused.
    pub out_of_range: u64,
}

/// How many peers that said HELLO the rig remembers for START (a bound:
/// the list is a fixed array, the oldest forgotten first).
pub const HELLO_PEERS: usize = 8;

/// The first channel of `v` outside `range`, as (channel, value).
fn out_of_range(v: &[f64], range: &[crate::rig::Span]) -> Option<(usize, f64)> {
    v.iter().zip(range).enumerate().find(|(_, (x, r))| !r.contains(**x)).map(|(i, (x, _))| (i, *x))
}

struct Session {
    peer: SocketAddr,
    last_seq: Option<u64>,
    last_reply: [u8; SIZE],
    last_packet_ns: u64,
}

fn measurement(r: &Reading, n_measurement: usize) -> Packet {
    let mut p = Packet::new(Kind::Measurement, r.sample).with_values(&r.measurement[..n_measurement]);
    p.t_s = r.t_s;
    p.actuated = r.actuated;
    p.state = r.state;
    p
}

fn reply_of(result: Result<Reading, RigError>, seq: u64, n_measurement: usize) -> Packet {
    match result {
        Ok(r) => measurement(&r, n_measurement),
        Err(RigError::Fault { fault, actuated, after_actuation }) => {
            let c = if after_actuation { code::PLANT_FAULT } else { code::MEASUREMENT_FAULT };
            let mut p = Packet::error(c, fault.sample as u64, &fault.reason);
            p.t_s = fault.t_s;
            p.actuated = actuated;
            p
        }
        Err(e) => Packet::error(code::SEQUENCE, seq, &e.to_string()),
    }
}

/// Serves `rig` on `sock` until `stop` is set (or, with `once`, the first
/// session ends). `log` gets one line per event (rate-limited for rejected
/// packets).
pub fn serve(
    sock: &UdpSocket,
    rig: &mut dyn RigIo,
    opts: &ServeOptions,
    stop: &AtomicBool,
    log: &mut dyn FnMut(&str),
) -> std::io::Result<ServeStats> {
    let info = rig.info();
    let mut stats = ServeStats::default();
    let mut session: Option<Session> = None;
    let mut hello_peers: [Option<SocketAddr>; HELLO_PEERS] = [None; HELLO_PEERS];
    let mut next_hello = 0usize;
    let mut buf = [0u8; SIZE + 1];
    let mut out = [0u8; SIZE];
    let tick = if opts.watchdog_ms > 0 { opts.watchdog_ms.clamp(1, 100) } else { 100 };
    sock.set_read_timeout(Some(Duration::from_millis(tick)))?;
    let send = |p: &Packet, to: SocketAddr, out: &mut [u8; SIZE]| {
        encode(p, out);
        // A reply that cannot be sent is a lost packet; the controller's
        // policy deals with it.
        let _ = sock.send_to(out, to);
    };
    loop {
        if stop.load(Ordering::Relaxed) {
            if let Some(s) = session.take() {
                let _ = rig.stop(&opts.safe[..info.n_command]);
                log(&format!(
                    "interrupted: safe command {:?} written, session with {} ended",
                    &opts.safe[..info.n_command],
                    s.peer
                ));
            }
            return Ok(stats);
        }
        let (n, from) = match sock.recv_from(&mut buf) {
            Ok(x) => x,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut | ErrorKind::Interrupted) => {
                if let Some(s) = &session {
                    let idle_ms = (now_ns() - s.last_packet_ns) / 1_000_000;
                    if opts.watchdog_ms > 0 && idle_ms >= opts.watchdog_ms {
                        let _ = rig.stop(&opts.safe[..info.n_command]);
                        log(&format!(
                            "watchdog: no packet from {} for {idle_ms} ms: safe command {:?} written, session ended",
                            s.peer,
                            &opts.safe[..info.n_command]
                        ));
                        stats.watchdog += 1;
                        session = None;
                        if opts.once {
                            return Ok(stats);
                        }
                    }
                }
                continue;
            }
            // ICMP errors from an earlier reply to a vanished controller.
            Err(e) if e.kind() == ErrorKind::ConnectionRefused => continue,
            Err(e) => return Err(e),
        };
        let p = match decode(&buf[..n]) {
            Ok(p) => p,
            Err(e) => {
                stats.rejected += 1;
                if stats.rejected <= 10 || stats.rejected % 1000 == 0 {
                    log(&format!("rejected packet #{} from {from}: {e}", stats.rejected));
                }
                send(&Packet::error(e.code(), 0, &e.to_string()), from, &mut out);
                continue;
            }
        };
        let ours = session.as_ref().is_some_and(|s| s.peer == from);
        if ours {
            if let Some(s) = session.as_mut() {
                s.last_packet_ns = now_ns();
            }
        }
        let refuse = |stats: &mut ServeStats, c: u32, why: &str, out: &mut [u8; SIZE]| {
            stats.refused += 1;
            send(&Packet::error(c, p.seq, why), from, out);
        };
        const BUSY: &str = "the rig is running a session with another controller";
        match p.kind {
            Kind::Hello => {
                send(&hello_reply(&info, &opts.scenario), from, &mut out);
                if !hello_peers.contains(&Some(from)) {
                    hello_peers[next_hello % HELLO_PEERS] = Some(from);
                    next_hello += 1;
                }
                if p.text() != opts.scenario && !p.text().is_empty() {
                    log(&format!("hello from {from} running scenario `{}` (this rig: `{}`)", p.text(), opts.scenario));
                }
            }
            Kind::Start => {
                if session.is_some() && !ours {
                    refuse(&mut stats, code::BUSY, BUSY, &mut out);
                    continue;
                }
                if !ours && !hello_peers.contains(&Some(from)) {
                    refuse(&mut stats, code::NO_HELLO, "START before HELLO from this address and port", &mut out);
                    continue;
                }
                let first = rig.start();
                let reply = reply_of(first, 0, info.n_measurement);
                encode(&reply, &mut out);
                let _ = sock.send_to(&out, from);
                stats.sessions += 1;
                log(&format!("session {} with {from}: started", stats.sessions));
                session = Some(Session { peer: from, last_seq: None, last_reply: out, last_packet_ns: now_ns() });
            }
            Kind::Command => {
                let Some(s) = session.as_mut().filter(|_| ours) else {
                    let (c, why) = if session.is_some() {
                        (code::BUSY, BUSY)
                    } else {
                        (code::NOT_STARTED, "command before START")
                    };
                    refuse(&mut stats, c, why, &mut out);
                    continue;
                };
                if p.channels as usize != info.n_command {
                    let why = format!("{} command channels, this rig takes {}", p.channels, info.n_command);
                    refuse(&mut stats, code::CHANNELS, &why, &mut out);
                    continue;
                }
                if s.last_seq == Some(p.seq) {
                    stats.duplicates += 1;
                    let _ = sock.send_to(&s.last_reply, from);
                    continue;
                }
                if s.last_seq.is_some_and(|l| p.seq < l) {
                    let why = format!("command for sample {} after sample {}", p.seq, s.last_seq.unwrap_or(0));
                    refuse(&mut stats, code::SEQUENCE, &why, &mut out);
                    continue;
                }
                if let Some((ch, v)) = out_of_range(p.channel_values(), &info.command_range) {
                    let r = info.command_range[ch];
                    let why = format!("command u[{ch}] = {v} outside the rig's range [{}, {}]", r.lo, r.hi);
                    stats.out_of_range += 1;
                    if stats.out_of_range <= 10 || stats.out_of_range % 1000 == 0 {
                        log(&format!(
                            "refused command #{} from {from} for sample {}: {why}",
                            stats.out_of_range, p.seq
                        ));
                    }
                    refuse(&mut stats, code::RANGE, &why, &mut out);
                    continue;
                }
                let result = rig.write(p.seq, p.channel_values()).and_then(|()| rig.read(p.seq + 1, u64::MAX));
                let reply = reply_of(result, p.seq, info.n_measurement);
                encode(&reply, &mut s.last_reply);
                s.last_seq = Some(p.seq);
                stats.commands += 1;
                let _ = sock.send_to(&s.last_reply, from);
            }
            Kind::Stop => {
                if !ours {
                    let (c, why) = if session.is_some() {
                        (code::BUSY, BUSY)
                    } else {
                        (code::NOT_STARTED, "STOP outside a session: the rig holds its safe command already")
                    };
                    refuse(&mut stats, c, why, &mut out);
                    continue;
                }
                let mut safe = opts.safe;
                let given = p.channel_values();
                let mut reply = Packet::new(Kind::Stop, p.seq);
                if given.len() == info.n_command {
                    match out_of_range(given, &info.command_range) {
                        None => safe[..given.len()].copy_from_slice(given),
                        Some((ch, v)) => {
                            stats.out_of_range += 1;
                            let r = info.command_range[ch];
                            let why = format!(
                                "STOP's safe command u[{ch}] = {v} outside the rig's range [{}, {}]: \
                                 the rig's own safe command written",
                                r.lo, r.hi
                            );
                            log(&format!("stop from {from}: {why}"));
                            reply = Packet::error(code::RANGE, p.seq, &why);
                        }
                    }
                }
                let _ = rig.stop(&safe[..info.n_command]);
                send(&reply, from, &mut out);
                log(&format!("stop from {from}: safe command {:?} written, session ended", &safe[..info.n_command]));
                session = None;
                if opts.once {
                    return Ok(stats);
                }
            }
            Kind::Measurement | Kind::Error => {
                refuse(&mut stats, code::KIND, "a rig does not accept measurement or error packets", &mut out);
            }
        }
    }
}
