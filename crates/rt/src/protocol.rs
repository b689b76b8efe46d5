//! The rig protocol: fixed-size, little-endian UDP datagrams between the
//! controller (`neuroctl rt`) and a rig process (`neuroctl rig`, or your own
//! program in front of a DAQ card).
//!
//! # Exchange
//!
//! ```text
//! controller                                rig
//!   HELLO  (what I expect)          ─────▶
//!                                   ◀─────  HELLO (system, T, channel counts, scenario)
//!   START                           ─────▶  reset to sample 0
//!                                   ◀─────  MEASUREMENT seq 0   (y_0, state at t_0)
//!   COMMAND seq k  (u_k)            ─────▶  write u_k, run the plant to t_{k+1}
//!                                   ◀─────  MEASUREMENT seq k+1 (y_{k+1}, DAC value of u_k, state)
//!   …                                       (one measurement per command packet)
//!   STOP  (the safe command)        ─────▶  write the safe command and hold it
//!                                   ◀─────  STOP (acknowledged)
//! ```
//!
//! **The session's peer.** A rig serves one controller at a time: the peer
//! (address and port) that said HELLO and then START. START from a peer
//! that has not said HELLO is refused ([`code::NO_HELLO`]); COMMAND and STOP
//! are accepted only from the session's peer (others get [`code::BUSY`]
//! during a session, [`code::NOT_STARTED`] outside one), so no other
//! program can set the command the rig holds. A command, or a STOP's safe
//! command, outside the rig's declared range is refused
//! ([`code::RANGE`], counted; for STOP the rig writes its own safe command).
//!
//! **HELLO from the rig** declares, besides T and the channel counts, the
//! range of each channel (NaN: not declared): `actuated` = [lo₀, hi₀, lo₁,
//! hi₁] for command channels 0 and 1, `state` = [lo₀, hi₀, …, lo₃, hi₃] for
//! measurement channels 0–3. The controller rejects a measurement outside
//! its channel's range ([`crate::guard`]).
//!
//! The rig steps exactly one sample per accepted command, so a simulated rig
//! computes the offline trajectory whatever the wall-clock timing. Sequence
//! rules on the rig's side (k = the next sample it expects):
//! - a command with seq k is applied;
//! - a repeat of the last applied command (seq k − 1) is answered again with
//!   the same reply, not applied twice (the controller's retransmission after
//!   a lost reply);
//! - a command with seq k + j (1 ≤ j ≤ [`MAX_CATCH_UP`]) first runs the j
//!   missing samples with the DAC holding its last value (a lost command
//!   packet: a real DAC holds its output), then applies it;
//! - anything else is answered with an `ERROR` of code [`code::SEQUENCE`].
//!
//! A rig in front of a real DAQ writes the DAC when the command arrives and
//! returns the measurement of the next sample; it should read the ADC as
//! close to t_{k+1} as it can (reading it at once makes the measurement up to
//! one sample early). It sends NaN in `state` (it does not know the true
//! plant state) and should write the safe command on its own when commands
//! stop arriving (the simulated rig's `--watchdog-ms`).
//!
//! # Packet ([`SIZE`] = 224 bytes, every field little-endian)
//!
//! | offset | type      | field      | meaning |
//! |-------:|-----------|------------|---------|
//! | 0      | `[u8; 4]` | `magic`    | `b"NCRT"` ([`MAGIC`]) |
//! | 4      | `u16`     | `version`  | [`VERSION`] (1) |
//! | 6      | `u8`      | `kind`     | [`Kind`]: 1 hello, 2 start, 3 command, 4 measurement, 5 stop, 6 error |
//! | 7      | `u8`      | `channels` | entries of `values` in use, 0–4 |
//! | 8      | `u64`     | `seq`      | the sample index k |
//! | 16     | `u32`     | `code`     | hello: [`SystemId`]; error: an error [`code`]; otherwise 0 |
//! | 20     | `u32`     | `reserved` | 0 |
//! | 24     | `f64`     | `t_s`      | the sample time t_k on the rig's clock (s) |
//! | 32     | `[f64; 4]`| `values`   | command: u_k; stop: the safe command; measurement: y_k; hello: `[T (s), command channels, measurement channels, state entries]` |
//! | 64     | `[f64; 4]`| `actuated` | measurement, error: the command of sample k − 1 as the actuator chain wrote it (after clamping and quantization), NaN when unknown |
//! | 96     | `[f64; 8]`| `state`    | measurement: the true plant state at t_k (simulated rig), NaN when unknown (a real DAQ) |
//! | 160    | `[u8; 64]`| `text`     | UTF-8, NUL-padded: hello: the scenario name; error: the reason |
//!
//! Channels per system: maglev (paper B) command `[DAC volts]`, measurement
//! `[ADC volts]`, state `[gap (m), velocity (m/s), coil current (A)]`;
//! X-Y table (paper A) command `[i_x, i_y]` (A), measurement the encoder
//! angles `[θ_x, θ_y]` (rad), state `[θ_x, θ̇_x, i_q,x, θ_y, θ̇_y, i_q,y]`.
//!
//! [`decode`] rejects a datagram of the wrong size, magic, version or kind,
//! more than 4 channels, a non-zero reserved field, text that is not UTF-8,
//! or a command or stop with a non-finite value in its channels; it never
//! panics on any input.

use std::fmt;

use crate::rig::{RigInfo, Span};

/// The first four bytes of every packet.
pub const MAGIC: [u8; 4] = *b"NCRT";
/// The protocol version this code speaks.
pub const VERSION: u16 = 1;
/// The size of every packet (bytes).
pub const SIZE: usize = 224;
/// Channels in `values` and `actuated`.
pub const CHANNELS: usize = 4;
/// Entries in `state`.
pub const STATE: usize = 8;
/// Bytes of `text`.
pub const TEXT: usize = 64;
/// The most missing samples a rig runs with the DAC held before a command
/// that jumps ahead (1 s at 1 kHz).
pub const MAX_CATCH_UP: u64 = 1000;

/// Error codes of an `ERROR` packet (`code`).
pub mod code {
    /// A datagram of the wrong size.
    pub const SIZE: u32 = 1;
    /// Wrong magic.
    pub const MAGIC: u32 = 2;
    /// Unsupported version.
    pub const VERSION: u32 = 3;
    /// Unknown kind, or a kind the receiver does not accept.
    pub const KIND: u32 = 4;
    /// Wrong channel count.
    pub const CHANNELS: u32 = 5;
    /// A non-finite command value.
    pub const NON_FINITE: u32 = 6;
    /// A command out of sequence.
    pub const SEQUENCE: u32 = 7;
    /// A command before START.
    pub const NOT_STARTED: u32 = 8;
    /// The rig is running a session with another controller.
    pub const BUSY: u32 = 9;
    /// The plant faulted while running the last command (`text`: why; `seq`, `t_s`: where).
    pub const PLANT_FAULT: u32 = 10;
    /// The measurement of the next sample is not finite.
    pub const MEASUREMENT_FAULT: u32 = 11;
    /// A non-zero reserved field or text that is not UTF-8.
    pub const RESERVED: u32 = 12;
    /// A command (or a STOP's safe command) outside the rig's declared range.
    pub const RANGE: u32 = 13;
    /// START from a peer that has not said HELLO.
    pub const NO_HELLO: u32 = 14;
}

/// The system a rig simulates or drives (`code` of a `HELLO`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum SystemId {
    /// Not said.
    Unknown = 0,
    /// Paper A's X-Y table (`meta.system = "xy-table"`).
    XyTable = 1,
    /// Paper B's maglev (`meta.system = "maglev"`).
    Maglev = 2,
}

impl SystemId {
    /// From a `HELLO`'s code.
    pub fn from_code(c: u32) -> Self {
        match c {
            1 => Self::XyTable,
            2 => Self::Maglev,
            _ => Self::Unknown,
        }
    }

    /// From `meta.system`.
    pub fn from_name(name: &str) -> Self {
        match name {
            "xy-table" => Self::XyTable,
            "maglev" => Self::Maglev,
            _ => Self::Unknown,
        }
    }

    /// `meta.system`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Unknown => "unknown",
            Self::XyTable => "xy-table",
            Self::Maglev => "maglev",
        }
    }
}

/// The message type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum Kind {
    /// Controller → rig: describe yourself; rig → controller: the description.
    Hello = 1,
    /// Controller → rig: reset to sample 0 and send its measurement.
    Start = 2,
    /// Controller → rig: the command of sample `seq`.
    Command = 3,
    /// Rig → controller: the measurement of sample `seq`.
    Measurement = 4,
    /// Controller → rig: write the safe command in `values` and end the
    /// session; rig → controller: acknowledged.
    Stop = 5,
    /// Either way: a rejected packet or a fault (`code`, `text`).
    Error = 6,
}

impl Kind {
    fn from_u8(b: u8) -> Option<Self> {
        Some(match b {
            1 => Self::Hello,
            2 => Self::Start,
            3 => Self::Command,
            4 => Self::Measurement,
            5 => Self::Stop,
            6 => Self::Error,
            _ => return None,
        })
    }
}

/// One decoded packet.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Packet {
    /// The message type.
    pub kind: Kind,
    /// Entries of `values` in use (≤ [`CHANNELS`]).
    pub channels: u8,
    /// The sample index k.
    pub seq: u64,
    /// The system (hello) or error code (error); 0 otherwise.
    pub code: u32,
    /// The sample time t_k (s).
    pub t_s: f64,
    /// The command, the measurement or the hello description.
    pub values: [f64; CHANNELS],
    /// The previous sample's command as written by the actuator; NaN when unknown.
    pub actuated: [f64; CHANNELS],
    /// The true plant state; NaN when unknown.
    pub state: [f64; STATE],
    /// NUL-padded UTF-8 text.
    pub text: [u8; TEXT],
}

impl Packet {
    /// A packet of `kind` and `seq`: no channels, zero values, NaN
    /// `actuated` and `state`, no text.
    pub fn new(kind: Kind, seq: u64) -> Self {
        Self {
            kind,
            channels: 0,
            seq,
            code: 0,
            t_s: 0.0,
            values: [0.0; CHANNELS],
            actuated: [f64::NAN; CHANNELS],
            state: [f64::NAN; STATE],
            text: [0; TEXT],
        }
    }

    /// Sets `values[..v.len()]` and `channels` (at most [`CHANNELS`] are kept).
    pub fn with_values(mut self, v: &[f64]) -> Self {
        let n = v.len().min(CHANNELS);
        self.values[..n].copy_from_slice(&v[..n]);
        self.channels = n as u8;
        self
    }

    /// Sets the text, cut at [`TEXT`] bytes on a character boundary.
    pub fn with_text(mut self, s: &str) -> Self {
        let mut n = s.len().min(TEXT);
        while !s.is_char_boundary(n) {
            n -= 1;
        }
        self.text = [0; TEXT];
        self.text[..n].copy_from_slice(&s.as_bytes()[..n]);
        self
    }

    /// The text up to its first NUL (decoded packets are valid UTF-8).
    pub fn text(&self) -> &str {
        let n = self.text.iter().position(|&b| b == 0).unwrap_or(TEXT);
        std::str::from_utf8(&self.text[..n]).unwrap_or("")
    }

    /// The channels in use.
    pub fn channel_values(&self) -> &[f64] {
        &self.values[..(self.channels as usize).min(CHANNELS)]
    }

    /// An `ERROR` packet with `code`, `seq` and a reason.
    pub fn error(code: u32, seq: u64, reason: &str) -> Self {
        Self { code, ..Self::new(Kind::Error, seq) }.with_text(reason)
    }
}

/// Why a datagram was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// Not [`SIZE`] bytes.
    Size(usize),
    /// Not [`MAGIC`].
    Magic,
    /// Another version.
    Version(u16),
    /// An unknown kind.
    Kind(u8),
    /// More than [`CHANNELS`] channels.
    Channels(u8),
    /// A non-zero reserved field or text that is not UTF-8.
    Reserved,
    /// A command or stop with a non-finite value.
    NonFinite,
}

impl DecodeError {
    /// The error code an `ERROR` reply carries.
    pub fn code(self) -> u32 {
        match self {
            Self::Size(_) => code::SIZE,
            Self::Magic => code::MAGIC,
            Self::Version(_) => code::VERSION,
            Self::Kind(_) => code::KIND,
            Self::Channels(_) => code::CHANNELS,
            Self::Reserved => code::RESERVED,
            Self::NonFinite => code::NON_FINITE,
        }
    }
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Size(n) => write!(f, "packet of {n} bytes, expected {SIZE}"),
            Self::Magic => write!(f, "bad magic (not an NCRT packet)"),
            Self::Version(v) => write!(f, "protocol version {v}, this side speaks {VERSION}"),
            Self::Kind(k) => write!(f, "unknown message type {k}"),
            Self::Channels(c) => write!(f, "{c} channels, at most {CHANNELS}"),
            Self::Reserved => write!(f, "non-zero reserved field or text that is not UTF-8"),
            Self::NonFinite => write!(f, "non-finite command value"),
        }
    }
}

impl std::error::Error for DecodeError {}

fn put_f64s(out: &mut [u8], at: usize, v: &[f64]) {
    for (i, x) in v.iter().enumerate() {
        out[at + 8 * i..at + 8 * i + 8].copy_from_slice(&x.to_le_bytes());
    }
}

fn get_f64(b: &[u8; SIZE], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(a)
}

/// Encodes `p` into `out`.
pub fn encode(p: &Packet, out: &mut [u8; SIZE]) {
    out[0..4].copy_from_slice(&MAGIC);
    out[4..6].copy_from_slice(&VERSION.to_le_bytes());
    out[6] = p.kind as u8;
    out[7] = p.channels.min(CHANNELS as u8);
    out[8..16].copy_from_slice(&p.seq.to_le_bytes());
    out[16..20].copy_from_slice(&p.code.to_le_bytes());
    out[20..24].copy_from_slice(&0u32.to_le_bytes());
    out[24..32].copy_from_slice(&p.t_s.to_le_bytes());
    put_f64s(out, 32, &p.values);
    put_f64s(out, 64, &p.actuated);
    put_f64s(out, 96, &p.state);
    out[160..224].copy_from_slice(&p.text);
}

/// Decodes a datagram; never panics.
pub fn decode(bytes: &[u8]) -> Result<Packet, DecodeError> {
    let b: &[u8; SIZE] = bytes.try_into().map_err(|_| DecodeError::Size(bytes.len()))?;
    if b[0..4] != MAGIC {
        return Err(DecodeError::Magic);
    }
    let version = u16::from_le_bytes([b[4], b[5]]);
    if version != VERSION {
        return Err(DecodeError::Version(version));
    }
    let kind = Kind::from_u8(b[6]).ok_or(DecodeError::Kind(b[6]))?;
    let channels = b[7];
    if channels as usize > CHANNELS {
        return Err(DecodeError::Channels(channels));
    }
    if b[20..24] != [0; 4] {
        return Err(DecodeError::Reserved);
    }
    let mut text = [0u8; TEXT];
    text.copy_from_slice(&b[160..224]);
    let end = text.iter().position(|&c| c == 0).unwrap_or(TEXT);
    if std::str::from_utf8(&text[..end]).is_err() {
        return Err(DecodeError::Reserved);
    }
    let mut p = Packet {
        kind,
        channels,
        seq: u64::from_le_bytes(b[8..16].try_into().map_err(|_| DecodeError::Size(bytes.len()))?),
        code: u32::from_le_bytes([b[16], b[17], b[18], b[19]]),
        t_s: get_f64(b, 24),
        values: [0.0; CHANNELS],
        actuated: [0.0; CHANNELS],
        state: [0.0; STATE],
        text,
    };
    for i in 0..CHANNELS {
        p.values[i] = get_f64(b, 32 + 8 * i);
        p.actuated[i] = get_f64(b, 64 + 8 * i);
    }
    for i in 0..STATE {
        p.state[i] = get_f64(b, 96 + 8 * i);
    }
    if matches!(kind, Kind::Command | Kind::Stop) && !p.channel_values().iter().all(|v| v.is_finite()) {
        return Err(DecodeError::NonFinite);
    }
    Ok(p)
}

/// The rig's HELLO reply for `info`, announcing `scenario` (module docs:
/// the channel ranges in `actuated` and `state`).
pub fn hello_reply(info: &RigInfo, scenario: &str) -> Packet {
    let mut p = Packet { code: info.system as u32, ..Packet::new(Kind::Hello, 0) }
        .with_values(&[info.dt_s, info.n_command as f64, info.n_measurement as f64, info.n_state as f64])
        .with_text(scenario);
    for j in 0..2 {
        p.actuated[2 * j] = info.command_range[j].lo;
        p.actuated[2 * j + 1] = info.command_range[j].hi;
    }
    for i in 0..CHANNELS {
        p.state[2 * i] = info.measurement_range[i].lo;
        p.state[2 * i + 1] = info.measurement_range[i].hi;
    }
    p
}

/// The channel ranges a rig's HELLO declares: (command, measurement);
/// [`Span::UNDECLARED`] where it declares none (or an invalid one).
pub fn hello_ranges(p: &Packet) -> ([Span; CHANNELS], [Span; CHANNELS]) {
    let valid = |s: Span| if s.is_declared() { s } else { Span::UNDECLARED };
    let mut command = [Span::UNDECLARED; CHANNELS];
    for (j, c) in command.iter_mut().enumerate().take(2) {
        *c = valid(Span::new(p.actuated[2 * j], p.actuated[2 * j + 1]));
    }
    let mut measurement = [Span::UNDECLARED; CHANNELS];
    for (i, m) in measurement.iter_mut().enumerate() {
        *m = valid(Span::new(p.state[2 * i], p.state[2 * i + 1]));
    }
    (command, measurement)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn measurement() -> Packet {
        let mut p = Packet::new(Kind::Measurement, 42).with_values(&[2.5, -1.0]);
        p.t_s = 0.042;
        p.actuated = [3.25, 0.0, f64::NAN, -0.0];
        p.state = [4e-3, 0.1, 1.2, f64::NAN, 5e-324, -2.5e-17, f64::INFINITY, 0.0];
        p.with_text("ball dropped to the floor")
    }

    fn bits(p: &Packet) -> Vec<u64> {
        p.values.iter().chain(&p.actuated).chain(&p.state).map(|v| v.to_bits()).chain([p.t_s.to_bits()]).collect()
    }

    #[test]
    fn a_packet_round_trips_bit_for_bit_including_nan_and_signed_zero() {
        let p = measurement();
        let mut buf = [0u8; SIZE];
        encode(&p, &mut buf);
        let q = decode(&buf).unwrap();
        assert_eq!((q.kind, q.channels, q.seq, q.code), (p.kind, p.channels, p.seq, p.code));
        assert_eq!(bits(&q), bits(&p));
        assert_eq!(q.text(), "ball dropped to the floor");
        assert_eq!(q.channel_values(), &[2.5, -1.0]);
    }

    #[test]
    fn the_layout_is_the_documented_one() {
        let mut p = Packet::new(Kind::Command, 0x0102_0304_0506_0708).with_values(&[1.5]);
        p.code = 0xAABB_CCDD;
        p.t_s = 2.0;
        let mut buf = [0u8; SIZE];
        encode(&p, &mut buf);
        assert_eq!(&buf[0..4], b"NCRT");
        assert_eq!(&buf[4..6], &[1, 0]);
        assert_eq!(buf[6], 3);
        assert_eq!(buf[7], 1);
        assert_eq!(&buf[8..16], &[8, 7, 6, 5, 4, 3, 2, 1]);
        assert_eq!(&buf[16..20], &[0xDD, 0xCC, 0xBB, 0xAA]);
        assert_eq!(&buf[24..32], &2.0f64.to_le_bytes());
        assert_eq!(&buf[32..40], &1.5f64.to_le_bytes());
        assert_eq!(&buf[64..72], &f64::NAN.to_le_bytes());
    }

    #[test]
    fn every_malformation_is_rejected_with_its_error() {
        let mut good = [0u8; SIZE];
        encode(&Packet::new(Kind::Command, 7).with_values(&[1.0, 2.0]), &mut good);
        assert!(decode(&good).is_ok());
        assert_eq!(decode(&good[..SIZE - 1]), Err(DecodeError::Size(SIZE - 1)));
        assert_eq!(decode(&[]), Err(DecodeError::Size(0)));
        let mut long = good.to_vec();
        long.push(0);
        assert_eq!(decode(&long), Err(DecodeError::Size(SIZE + 1)));
        let cases: [(usize, u8, DecodeError); 5] = [
            (0, b'X', DecodeError::Magic),
            (4, 2, DecodeError::Version(2)),
            (6, 9, DecodeError::Kind(9)),
            (7, 5, DecodeError::Channels(5)),
            (21, 1, DecodeError::Reserved),
        ];
        for (at, byte, want) in cases {
            let mut b = good;
            b[at] = byte;
            assert_eq!(decode(&b), Err(want), "byte {at}");
        }
        let mut b = good;
        b[160] = 0xFF; // not UTF-8
        assert_eq!(decode(&b), Err(DecodeError::Reserved));
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for kind in [Kind::Command, Kind::Stop] {
                let mut b = [0u8; SIZE];
                encode(&Packet::new(kind, 7).with_values(&[1.0, bad]), &mut b);
                assert_eq!(decode(&b), Err(DecodeError::NonFinite), "{kind:?} {bad}");
            }
        }
        // A non-finite value outside the channels in use, or in a
        // measurement (a sensor fault is the rig's to report), is accepted.
        let mut b = [0u8; SIZE];
        encode(&Packet::new(Kind::Command, 7).with_values(&[1.0]), &mut b);
        b[40..48].copy_from_slice(&f64::NAN.to_le_bytes());
        assert!(decode(&b).is_ok());
        encode(&Packet::new(Kind::Measurement, 7).with_values(&[f64::NAN]), &mut b);
        assert!(decode(&b).is_ok());
    }

    #[test]
    fn a_hello_carries_the_channel_ranges_and_undeclared_ones_stay_undeclared() {
        let mut info = RigInfo {
            system: SystemId::XyTable,
            dt_s: 1e-3,
            n_command: 2,
            n_measurement: 2,
            n_state: 6,
            command_range: [Span::UNDECLARED; CHANNELS],
            measurement_range: [Span::UNDECLARED; CHANNELS],
        };
        info.command_range[..2].copy_from_slice(&[Span::new(-3.0, 3.0), Span::new(-2.5, 2.5)]);
        info.measurement_range[..2].copy_from_slice(&[Span::new(0.0, 314.0), Span::new(-1.0, 200.0)]);
        let mut b = [0u8; SIZE];
        encode(&hello_reply(&info, "xy-circle"), &mut b);
        let p = decode(&b).unwrap();
        assert_eq!((p.kind, p.code, p.text()), (Kind::Hello, 1, "xy-circle"));
        assert_eq!(p.channel_values(), &[1e-3, 2.0, 2.0, 6.0]);
        let (c, m) = hello_ranges(&p);
        assert_eq!(&c[..2], &info.command_range[..2]);
        assert_eq!(&m[..2], &info.measurement_range[..2]);
        assert!(!c[2].is_declared() && !m[2].is_declared() && !m[3].is_declared());
        // NaN ends or lo > hi declare nothing.
        let mut q = Packet::new(Kind::Hello, 0);
        q.actuated = [1.0, 0.0, f64::NAN, 1.0];
        let (c, m) = hello_ranges(&q);
        assert!(c.iter().all(|s| !s.is_declared()) && m.iter().all(|s| !s.is_declared()));
    }

    #[test]
    fn text_is_cut_on_a_character_boundary() {
        let long = "é".repeat(40); // 80 bytes
        let p = Packet::new(Kind::Error, 0).with_text(&long);
        assert_eq!(p.text().len(), 64);
        assert!(p.text().chars().all(|c| c == 'é'));
        let mut buf = [0u8; SIZE];
        encode(&p, &mut buf);
        assert_eq!(decode(&buf).unwrap().text(), p.text());
    }

    #[test]
    fn error_codes_are_distinct() {
        let errors = [
            DecodeError::Size(0),
            DecodeError::Magic,
            DecodeError::Version(0),
            DecodeError::Kind(0),
            DecodeError::Channels(9),
            DecodeError::Reserved,
            DecodeError::NonFinite,
        ];
        let mut codes: Vec<u32> = errors.iter().map(|e| e.code()).collect();
        codes.sort_unstable();
        codes.dedup();
        assert_eq!(codes.len(), errors.len());
        for e in errors {
            assert!(!e.to_string().is_empty());
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]

        #[test]
        fn decoding_arbitrary_bytes_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = decode(&bytes);
        }

        #[test]
        fn decoding_a_valid_packet_with_any_byte_changed_never_panics(at in 0..SIZE, byte in any::<u8>(), seq in any::<u64>()) {
            let mut b = [0u8; SIZE];
            encode(&measurement().with_values(&[1.0]), &mut b);
            b[8..16].copy_from_slice(&seq.to_le_bytes());
            b[at] = byte;
            let _ = decode(&b);
        }

        #[test]
        fn any_finite_command_round_trips(seq in any::<u64>(), v in proptest::collection::vec(-1e300f64..1e300, 0..=4), t in any::<f64>()) {
            let mut p = Packet::new(Kind::Command, seq).with_values(&v);
            p.t_s = t;
            let mut b = [0u8; SIZE];
            encode(&p, &mut b);
            let q = decode(&b).unwrap();
            prop_assert_eq!(q.seq, seq);
            prop_assert_eq!(q.channel_values(), &v[..]);
            prop_assert_eq!(q.t_s.to_bits(), t.to_bits());
        }
    }
}
