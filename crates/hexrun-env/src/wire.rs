//! Every format that crosses a layer, one table each: failure codes, contact codes, event kinds,
//! and the saved-state layout (versioned, one field list for writing and reading; a saved env
//! state carries the fingerprint of its configuration, [`crate::EnvConfig::fingerprint`]). The
//! info fields of a step are [`crate::info::INFO_FIELDS`]. The binding exports these tables to
//! Python, which iterates them.

use crate::action::{self, NUM_FEEDFORWARD};
use crate::error::EnvError;
use hexrun_core::{Contact, EventKind, Failure, Leg, SimState, NUM_LEGS};

// ---- Failure reasons ----------------------------------------------------------------------------

/// A failure as a small integer: 0 none, 1 height out of bounds, 2 pitch out of bounds,
/// 3 non-finite state, 4 event storm, 5 time out of range, 10 + leg index for a hip below ground. The match is the
/// table: a new [`Failure`] does not compile until it has a code here and a row in [`failures`].
pub fn failure_code(f: Option<Failure>) -> u8 {
    match f {
        None => 0,
        Some(Failure::HeightOutOfBounds) => 1,
        Some(Failure::PitchOutOfBounds) => 2,
        Some(Failure::NonFinite) => 3,
        Some(Failure::EventStorm) => 4,
        Some(Failure::TimeOutOfRange) => 5,
        Some(Failure::HipBelowGround(leg)) => 10 + leg.index() as u8,
    }
}

/// Every failure (the rows of the failure table).
pub fn failures() -> impl Iterator<Item = Failure> {
    [
        Failure::HeightOutOfBounds,
        Failure::PitchOutOfBounds,
        Failure::NonFinite,
        Failure::EventStorm,
        Failure::TimeOutOfRange,
    ]
    .into_iter()
    .chain(Leg::ALL.into_iter().map(Failure::HipBelowGround))
}

/// The inverse of [`failure_code`]: `Ok(None)` for 0, an error for a code no failure has.
pub fn failure_from_code(c: u8) -> Result<Option<Failure>, EnvError> {
    if c == 0 {
        return Ok(None);
    }
    failures()
        .find(|f| failure_code(Some(*f)) == c)
        .map(Some)
        .ok_or_else(|| EnvError::State(format!("unknown failure code {c}")))
}

/// (code, reason) of every failure, for the binding.
pub fn failure_table() -> Vec<(u8, &'static str)> {
    failures().map(|f| (failure_code(Some(f)), f.reason())).collect()
}

// ---- Contact codes ------------------------------------------------------------------------------

/// The contact modes: (mode, code, name). Stance is code > 0; slip is code >= 2.
pub const CONTACTS: [(Contact, u8, &str); 4] = [
    (Contact::Swing, 0, "swing"),
    (Contact::Stick, 1, "stick"),
    (Contact::Slip { dir: 1 }, 2, "slip_forward"),
    (Contact::Slip { dir: -1 }, 3, "slip_backward"),
];

/// The code of a contact mode.
pub fn contact_code(c: Contact) -> u8 {
    let c = match c {
        Contact::Slip { dir } => Contact::Slip { dir: if dir > 0 { 1 } else { -1 } },
        other => other,
    };
    CONTACTS.iter().find(|(m, _, _)| *m == c).map_or(0, |r| r.1)
}

/// The contact mode of a code.
pub fn contact_from_code(code: u8) -> Result<Contact, EnvError> {
    CONTACTS
        .iter()
        .find(|r| r.1 == code)
        .map(|r| r.0)
        .ok_or_else(|| EnvError::State(format!("unknown contact code {code}")))
}

// ---- Event kinds ------------------------------------------------------------------------------

/// The name of an event kind (the `kind` of an event tuple in Python). The match is the table: a
/// new [`EventKind`] does not compile until it has a name here and a row in [`EVENT_KINDS`].
pub fn event_kind_name(k: EventKind) -> &'static str {
    match k {
        EventKind::Touchdown => "touchdown",
        EventKind::Liftoff => "liftoff",
        EventKind::SlipStart => "slip_start",
        EventKind::SlipStop => "slip_stop",
        EventKind::SlipReverse => "slip_reverse",
        EventKind::Apex => "apex",
    }
}

/// Every event kind (the rows of the table).
pub const EVENT_KINDS: [EventKind; 6] = [
    EventKind::Touchdown,
    EventKind::Liftoff,
    EventKind::SlipStart,
    EventKind::SlipStop,
    EventKind::SlipReverse,
    EventKind::Apex,
];

// ---- Saved states -------------------------------------------------------------------------------

/// A visitor over the fields of a saved state: the writer reads each field, the reader sets it.
/// One `fields` function per type lists them once for both.
pub trait Fields {
    /// A number.
    fn f64(&mut self, v: &mut f64);
    /// A 64-bit integer.
    fn u64(&mut self, v: &mut u64);
    /// A byte.
    fn u8(&mut self, v: &mut u8);
    /// A length-prefixed sequence of numbers.
    fn f64s(&mut self, v: &mut Vec<f64>);
}

/// Writes fields little-endian.
pub struct Writer(pub Vec<u8>);

impl Fields for Writer {
    fn f64(&mut self, v: &mut f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: &mut u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u8(&mut self, v: &mut u8) {
        self.0.push(*v);
    }
    fn f64s(&mut self, v: &mut Vec<f64>) {
        self.0.extend_from_slice(&(v.len() as u64).to_le_bytes());
        for x in v.iter() {
            self.0.extend_from_slice(&x.to_le_bytes());
        }
    }
}

/// Reads fields; the first problem is kept (later reads yield zeros).
pub struct Reader<'a> {
    rest: &'a [u8],
    /// The first error, if any.
    pub error: Option<String>,
}

impl<'a> Reader<'a> {
    /// A reader over `bytes`.
    pub fn new(bytes: &'a [u8]) -> Self {
        Reader { rest: bytes, error: None }
    }
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        if self.error.is_some() {
            return None;
        }
        if self.rest.len() < n {
            self.error = Some("truncated state".into());
            return None;
        }
        let (a, b) = self.rest.split_at(n);
        self.rest = b;
        Some(a)
    }
    fn word(&mut self) -> [u8; 8] {
        self.take(8).and_then(|b| b.try_into().ok()).unwrap_or([0; 8])
    }
    /// Ends reading: an error if something was wrong or bytes are left.
    pub fn finish(self) -> Result<(), EnvError> {
        match self.error {
            Some(e) => Err(EnvError::State(e)),
            None if !self.rest.is_empty() => Err(EnvError::State("trailing bytes in state".into())),
            None => Ok(()),
        }
    }
}

impl Fields for Reader<'_> {
    fn f64(&mut self, v: &mut f64) {
        *v = f64::from_le_bytes(self.word());
    }
    fn u64(&mut self, v: &mut u64) {
        *v = u64::from_le_bytes(self.word());
    }
    fn u8(&mut self, v: &mut u8) {
        *v = self.take(1).map_or(0, |b| b[0]);
    }
    fn f64s(&mut self, v: &mut Vec<f64>) {
        let n = u64::from_le_bytes(self.word());
        if n > (self.rest.len() / 8) as u64 {
            if self.error.is_none() {
                self.error = Some(format!("bad sequence length {n} in state"));
            }
            return;
        }
        v.clear();
        for _ in 0..n {
            v.push(f64::from_le_bytes(self.word()));
        }
    }
}

/// The fields of an engine state. Contacts and the failure go through their code tables; a
/// reader reports unknown codes.
pub fn sim_state_fields(s: &mut SimState, f: &mut dyn Fields, bad: &mut Option<String>) {
    f.f64(&mut s.t);
    for v in s.y.iter_mut() {
        f.f64(v);
    }
    for c in s.contact.iter_mut() {
        let mut code = contact_code(*c);
        f.u8(&mut code);
        match contact_from_code(code) {
            Ok(m) => *c = m,
            Err(e) => *bad = Some(e.to_string()),
        }
    }
    for v in s.foot_z.iter_mut() {
        f.f64(v);
    }
    let mut ff = action::to_vec(&s.feedforward);
    for v in ff.iter_mut() {
        f.f64(v);
    }
    s.feedforward = action::from_vec(&ff);
    f.f64(&mut s.liftoff_loss);
    f.f64(&mut s.foot_ke_loss);
    let mut slipped = u8::from(s.slipped);
    f.u8(&mut slipped);
    s.slipped = slipped != 0;
    let mut code = failure_code(s.failure);
    f.u8(&mut code);
    match failure_from_code(code) {
        Ok(x) => s.failure = x,
        Err(e) => *bad = Some(e.to_string()),
    }
}

/// Header of an engine state: magic and version. A layout change bumps the version.
pub const SIM_STATE_MAGIC: &[u8; 6] = b"HEXSIM";
/// Version of the engine-state layout.
pub const SIM_STATE_VERSION: u16 = 2;
/// Header of an env state.
pub const ENV_STATE_MAGIC: &[u8; 6] = b"HEXENV";
/// Version of the env-state layout (1: the unversioned layout of hexrun 0.1.0).
pub const ENV_STATE_VERSION: u16 = 2;

/// Writes a header.
pub fn write_header(out: &mut Vec<u8>, magic: &[u8; 6], version: u16) {
    out.extend_from_slice(magic);
    out.extend_from_slice(&version.to_le_bytes());
}

/// Checks and strips a header.
pub fn read_header<'a>(
    bytes: &'a [u8],
    magic: &[u8; 6],
    version: u16,
    what: &str,
) -> Result<&'a [u8], EnvError> {
    if bytes.len() < 8 || &bytes[..6] != magic {
        return Err(EnvError::State(format!("not a hexrun {what} (bad header)")));
    }
    let v = u16::from_le_bytes([bytes[6], bytes[7]]);
    if v != version {
        return Err(EnvError::State(format!(
            "a {what} of layout version {v}; this hexrun reads version {version} only"
        )));
    }
    Ok(&bytes[8..])
}

/// Serialises an engine state (versioned).
pub fn sim_state_to_bytes(s: &SimState) -> Vec<u8> {
    let mut out = Vec::with_capacity(8 + 8 * (1 + s.y.len() + NUM_LEGS + NUM_FEEDFORWARD + 2) + NUM_LEGS + 2);
    write_header(&mut out, SIM_STATE_MAGIC, SIM_STATE_VERSION);
    let mut w = Writer(out);
    let mut s = s.clone();
    sim_state_fields(&mut s, &mut w, &mut None);
    w.0
}

/// Reads an engine state written by [`sim_state_to_bytes`] (not checked for physical sense;
/// see [`crate::limits::check_sim_state`]).
pub fn sim_state_from_bytes(bytes: &[u8]) -> Result<SimState, EnvError> {
    let body = read_header(bytes, SIM_STATE_MAGIC, SIM_STATE_VERSION, "simulator state")?;
    let mut s = hexrun_core::Simulator::new(crate::orbit::paper_params())
        .map(|sim| sim.snapshot())
        .map_err(EnvError::Param)?;
    let mut r = Reader::new(body);
    let mut bad = None;
    sim_state_fields(&mut s, &mut r, &mut bad);
    r.finish()?;
    if let Some(e) = bad {
        return Err(EnvError::State(e));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip() {
        let mut seen = std::collections::HashSet::new();
        for f in failures() {
            let c = failure_code(Some(f));
            assert!(c != 0 && seen.insert(c));
            assert_eq!(failure_from_code(c).unwrap(), Some(f));
        }
        assert!(failure_from_code(99).is_err());
        let names: std::collections::HashSet<_> = EVENT_KINDS.iter().map(|&k| event_kind_name(k)).collect();
        assert_eq!(names.len(), EVENT_KINDS.len());
        for (m, c, _) in CONTACTS {
            assert_eq!(contact_code(m), c);
            assert_eq!(contact_from_code(c).unwrap(), m);
        }
    }
}
