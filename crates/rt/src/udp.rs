//! [`UdpRig`]: a rig process reached over UDP ([`crate::protocol`]).
//!
//! The socket is connected to the rig, so the kernel drops datagrams from
//! anyone else and reports an ICMP "port unreachable" (the rig process is
//! gone) as "connection refused" on the next receive: the loop sees a dead
//! rig on the same machine at once, and one on another machine by its
//! missing measurements. Receiving waits with `ppoll` until the sample's
//! deadline, nanosecond resolution; packets for other samples are counted
//! and dropped.
//!
//! **Start-up** waits for the rig: HELLO is sent every
//! [`HELLO_WAIT_NS`] (250 ms) without an answer, and after "connection
//! refused" (no process bound to the port yet) again after
//! [`REFUSED_RETRY_NS`] (100 ms), until the connect timeout; the caller is
//! told once, in one line, what it is waiting for. So a rig started after
//! the controller, within the timeout, is found.
//!
//! **Replays.** A measurement whose sequence number is older than the last
//! one accepted, or equal to it with other contents, is a replay: the read
//! returns [`RigError::Rejected`] at once (the sample is rejected,
//! [`crate::guard`]). An exact repeat of the last accepted datagram (the
//! rig's answer to a retransmission) and a late reading not yet seen are
//! only stale.

use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::os::fd::AsRawFd;

use neuroctl_sim::error::num;
use neuroctl_sim::trace::Fault;

use crate::guard::{Reject, Rule};
use crate::os::{now_ns, sleep_until_ns, wait_readable};
use crate::protocol::{code, decode, encode, hello_ranges, Kind, Packet, SystemId, CHANNELS, SIZE};
use crate::rig::{Reading, RigCounters, RigError, RigInfo, RigIo};

/// How long each HELLO waits for its answer before it is sent again.
pub const HELLO_WAIT_NS: u64 = 250_000_000;
/// The pause before the next HELLO after "connection refused" (nothing
/// listens on the rig's port yet).
pub const REFUSED_RETRY_NS: u64 = 100_000_000;
/// The default connect timeout (s): long enough for a rig process started
/// at the same time to bind its port on a loaded machine.
pub const DEFAULT_CONNECT_TIMEOUT_S: f64 = 5.0;
/// How long START waits for the first measurement, per try.
const START_WAIT_NS: u64 = 500_000_000;
const START_TRIES: u32 = 3;
/// How long STOP waits for its acknowledgement.
const STOP_WAIT_NS: u64 = 100_000_000;

/// A rig process over UDP.
#[derive(Debug)]
pub struct UdpRig {
    sock: UdpSocket,
    peer: SocketAddr,
    info: RigInfo,
    rig_scenario: String,
    counters: RigCounters,
    dt_s: f64,
    next_k: u64,
    /// The last measurement accepted: its sequence number and datagram.
    last_seq: u64,
    last_bytes: [u8; SIZE],
}

fn unreachable(e: std::io::Error) -> RigError {
    if e.kind() == ErrorKind::ConnectionRefused {
        RigError::Unreachable("connection refused (no rig process at that address)".into())
    } else {
        RigError::Unreachable(e.to_string())
    }
}

impl UdpRig {
    /// Connects to the rig at `addr` (`HOST:PORT`) and checks, by HELLO,
    /// that it is the rig `expect` describes (system, sample period, channel
    /// counts), waiting up to `timeout_s` for it to answer (module docs);
    /// `waiting` gets one line when the first HELLO is not answered at once.
    /// `scenario` is the controller's scenario name (sent for the rig's
    /// log). The channel ranges are the rig's where it declares them, else
    /// `expect`'s.
    pub fn connect(
        addr: &str,
        expect: RigInfo,
        scenario: &str,
        timeout_s: f64,
        waiting: &mut dyn FnMut(&str),
    ) -> Result<Self, String> {
        let peer = addr
            .to_socket_addrs()
            .map_err(|e| format!("cannot resolve rig address `{addr}`: {e}"))?
            .next()
            .ok_or_else(|| format!("rig address `{addr}` resolves to nothing"))?;
        let local = if peer.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" };
        let sock = UdpSocket::bind(local).map_err(|e| format!("cannot open a UDP socket: {e}"))?;
        sock.connect(peer).map_err(|e| format!("cannot connect to {peer}: {e}"))?;
        sock.set_nonblocking(true).map_err(|e| format!("cannot make the socket non-blocking: {e}"))?;
        let mut rig = Self {
            sock,
            peer,
            info: expect,
            rig_scenario: String::new(),
            counters: RigCounters::default(),
            dt_s: expect.dt_s,
            next_k: 0,
            last_seq: 0,
            last_bytes: [0; SIZE],
        };
        let hello = Packet { code: expect.system as u32, ..Packet::new(Kind::Hello, 0) }
            .with_values(&[expect.dt_s, expect.n_command as f64, expect.n_measurement as f64, expect.n_state as f64])
            .with_text(scenario);
        let timeout_ns = (timeout_s.max(0.0) * 1e9).min(u64::MAX as f64 / 2.0) as u64;
        let give_up = now_ns().saturating_add(timeout_ns);
        let mut told = false;
        let mut refused;
        let reply = loop {
            let now = now_ns();
            let answer = match rig.send(&hello) {
                Err(e) => Err(e),
                Ok(()) => rig.wait_for(|p| p.kind == Kind::Hello, now + HELLO_WAIT_NS.min(give_up.saturating_sub(now))),
            };
            match answer {
                Ok(p) => break p,
                Err(RigError::Timeout) => refused = false,
                Err(RigError::Unreachable(_)) => {
                    refused = true;
                    sleep_until_ns(now_ns().saturating_add(REFUSED_RETRY_NS).min(give_up));
                }
                Err(e) => return Err(format!("rig at {peer}: {e}")),
            }
            if now_ns() >= give_up {
                let what = if refused { "connection refused: nothing listens there" } else { "no answer" };
                return Err(format!(
                    "no rig answered HELLO at udp://{peer} within {timeout_s} s (--connect-timeout; last try: \
                     {what}); is `neuroctl rig SCENARIO --listen {peer}` running?"
                ));
            }
            if !told {
                told = true;
                waiting(&format!(
                    "waiting up to {timeout_s} s for a rig to answer HELLO at udp://{peer} (start it with \
                     `neuroctl rig SCENARIO --listen {peer}`)"
                ));
            }
        };
        let p = reply;
        let system = SystemId::from_code(p.code);
        let got = (p.values[0], p.values[1] as usize, p.values[2] as usize);
        let want = (expect.dt_s, expect.n_command, expect.n_measurement);
        if system != expect.system || got != want {
            return Err(format!(
                "the rig at {peer} is a {} rig with T = {} s, {} command and {} measurement channels; \
                 this scenario needs a {} rig with T = {} s, {} and {}",
                system.name(),
                // T as the rig sent it, short (1e300, not 301 digits).
                num(got.0),
                got.1,
                got.2,
                expect.system.name(),
                num(want.0),
                want.1,
                want.2
            ));
        }
        rig.info.n_state = (p.values[3] as usize).min(crate::protocol::STATE);
        let (command, measurement) = hello_ranges(&p);
        for (mine, theirs) in
            rig.info.command_range.iter_mut().zip(command).chain(rig.info.measurement_range.iter_mut().zip(measurement))
        {
            if theirs.is_declared() {
                *mine = theirs;
            }
        }
        rig.rig_scenario = p.text().to_string();
        Ok(rig)
    }

    /// The scenario name the rig announced.
    pub fn rig_scenario(&self) -> &str {
        &self.rig_scenario
    }

    /// The rig's address.
    pub fn peer(&self) -> SocketAddr {
        self.peer
    }

    fn send(&self, p: &Packet) -> Result<(), RigError> {
        let mut buf = [0u8; SIZE];
        encode(p, &mut buf);
        match self.sock.send(&buf) {
            Ok(_) => Ok(()),
            // A full socket buffer drops the datagram, as the network may:
            // the reading will be missing and the overrun policy applies.
            Err(e) if e.kind() == ErrorKind::WouldBlock => Ok(()),
            Err(e) => Err(unreachable(e)),
        }
    }

    /// Receives until a packet `want` accepts, an error packet, or the deadline.
    #[inline]
    fn wait_for(&mut self, want: impl Fn(&Packet) -> bool, deadline_ns: u64) -> Result<Packet, RigError> {
        let mut buf = [0u8; SIZE + 1];
        loop {
            match self.sock.recv(&mut buf) {
                Ok(n) => {
                    self.counters.received += 1;
                    match decode(&buf[..n]) {
                        Ok(p) if want(&p) => return Ok(p),
                        Ok(p) if p.kind == Kind::Error => return Err(self.error_packet(&p)),
                        Ok(_) => self.counters.stale += 1,
                        Err(_) => self.counters.rejected += 1,
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    let now = now_ns();
                    if now >= deadline_ns {
                        return Err(RigError::Timeout);
                    }
                    wait_readable(self.sock.as_raw_fd(), deadline_ns - now);
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(unreachable(e)),
            }
        }
    }

    /// Takes `p` (received as `bytes`) as the reading of its sample.
    #[inline]
    fn accept(&mut self, p: &Packet, bytes: &[u8]) -> Reading {
        self.last_seq = p.seq;
        self.last_bytes.copy_from_slice(&bytes[..SIZE]);
        reading(p)
    }

    fn error_packet(&self, p: &Packet) -> RigError {
        match p.code {
            code::PLANT_FAULT | code::MEASUREMENT_FAULT => RigError::Fault {
                fault: Fault::new(p.text(), p.t_s, p.seq as usize),
                actuated: p.actuated,
                after_actuation: p.code == code::PLANT_FAULT,
            },
            // The fault that ends the run names the sample; the text does not repeat it.
            c => RigError::Protocol(format!("{} (error code {c})", p.text())),
        }
    }
}

fn reading(p: &Packet) -> Reading {
    let mut measurement = [f64::NAN; CHANNELS];
    measurement[..p.channel_values().len()].copy_from_slice(p.channel_values());
    Reading { sample: p.seq, t_s: p.t_s, measurement, actuated: p.actuated, state: p.state }
}

impl RigIo for UdpRig {
    fn info(&self) -> RigInfo {
        self.info
    }

    fn start(&mut self) -> Result<Reading, RigError> {
        let start = Packet::new(Kind::Start, 0);
        let mut last = RigError::Timeout;
        for _ in 0..START_TRIES {
            self.send(&start)?;
            let n = self.info.n_measurement;
            let first = |p: &Packet| p.kind == Kind::Measurement && p.seq == 0 && p.channels as usize == n;
            match self.wait_for(first, now_ns() + START_WAIT_NS) {
                Ok(p) => {
                    let mut b = [0u8; SIZE];
                    encode(&p, &mut b);
                    return Ok(self.accept(&p, &b));
                }
                Err(RigError::Timeout) => last = RigError::Timeout,
                Err(e) => return Err(e),
            }
        }
        Err(last)
    }

    #[inline]
    fn write(&mut self, k: u64, command: &[f64]) -> Result<(), RigError> {
        let p = Packet { t_s: k as f64 * self.dt_s, ..Packet::new(Kind::Command, k) }.with_values(command);
        self.next_k = k + 1;
        self.send(&p)
    }

    #[inline]
    fn read(&mut self, k: u64, deadline_ns: u64) -> Result<Reading, RigError> {
        let mut buf = [0u8; SIZE + 1];
        loop {
            match self.sock.recv(&mut buf) {
                Ok(n) => {
                    self.counters.received += 1;
                    match decode(&buf[..n]) {
                        Ok(p) if p.kind == Kind::Measurement && p.channels as usize != self.info.n_measurement => {
                            self.counters.rejected += 1
                        }
                        Ok(p) if p.kind == Kind::Measurement && p.seq == k => return Ok(self.accept(&p, &buf[..n])),
                        // A replay (module docs): older than the last one
                        // accepted, or the same number with other contents.
                        Ok(p)
                            if p.kind == Kind::Measurement
                                && (p.seq < self.last_seq
                                    || (p.seq == self.last_seq && buf[..n] != self.last_bytes)) =>
                        {
                            self.counters.replayed += 1;
                            return Err(RigError::Rejected(Reject {
                                rule: Rule::Replayed { last: self.last_seq },
                                channel: 0,
                                value: p.values[0],
                                seq: p.seq,
                            }));
                        }
                        // An error about an old command is stale; faults always count.
                        Ok(p)
                            if p.kind == Kind::Error
                                && (p.seq + 1 >= k
                                    || matches!(p.code, code::PLANT_FAULT | code::MEASUREMENT_FAULT)) =>
                        {
                            return Err(self.error_packet(&p))
                        }
                        Ok(_) => self.counters.stale += 1,
                        Err(_) => self.counters.rejected += 1,
                    }
                }
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    let now = now_ns();
                    if now >= deadline_ns {
                        return Err(RigError::Timeout);
                    }
                    wait_readable(self.sock.as_raw_fd(), deadline_ns - now);
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(unreachable(e)),
            }
        }
    }

    fn stop(&mut self, safe: &[f64]) -> Result<bool, RigError> {
        self.send(&Packet::new(Kind::Stop, self.next_k).with_values(safe))?;
        match self.wait_for(|p| p.kind == Kind::Stop, now_ns() + STOP_WAIT_NS) {
            Ok(_) => Ok(true),
            Err(_) => Ok(false),
        }
    }

    fn counters(&self) -> RigCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::hello_reply;

    /// A rig on loopback answering one HELLO with `info`.
    fn hello_rig(info: RigInfo) -> (String, std::thread::JoinHandle<()>) {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
        sock.set_read_timeout(Some(std::time::Duration::from_secs(10))).unwrap();
        let addr = sock.local_addr().unwrap().to_string();
        let h = std::thread::spawn(move || {
            let mut b = [0u8; SIZE + 1];
            if let Ok((n, from)) = sock.recv_from(&mut b) {
                assert_eq!(decode(&b[..n]).unwrap().kind, Kind::Hello);
                let mut out = [0u8; SIZE];
                encode(&hello_reply(&info, "far"), &mut out);
                sock.send_to(&out, from).unwrap();
            }
        });
        (addr, h)
    }

    #[test]
    fn a_rig_announcing_a_huge_or_tiny_period_is_refused_in_a_short_line() {
        let want = crate::systems::info(SystemId::Maglev, 1e-3).unwrap();
        for (t, shown) in [(1e300, "T = 1e300 s"), (1e-300, "T = 1e-300 s")] {
            let (addr, h) = hello_rig(RigInfo { dt_s: t, ..want });
            let Err(e) = UdpRig::connect(&addr, want, "mine", 5.0, &mut |_| {}) else {
                panic!("a rig with T = {t} s is accepted");
            };
            h.join().unwrap();
            assert!(e.contains(shown) && e.contains("T = 0.001 s"), "{e}");
            // The line is as long as for any other period: no 301 digits.
            assert!(e.len() < 200, "{} characters: {e}", e.len());
        }
    }
}
