//! Fuzz target for the CDR decoding of every message type a suite node subscribes to, on
//! stable Rust. Seeds: the DATA payloads of the RTPS corpus (the suite's own traffic,
//! vendor/rustdds/fuzz/corpus/rtps) and one sample of each type with every sequence filled.
//! `replay_the_cdr_corpus` decodes each seed as each type; `fuzz_cdr_for_a_while` mutates them
//! for SUITE_FUZZ_SECONDS (default 0: skipped) from SUITE_FUZZ_SEED. No input may make a decode
//! allocate more than a few times its own length: a length or count from the wire is checked
//! against the bytes that remain before anything is allocated.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use byteorder::{BigEndian, LittleEndian};
use manipulator_msgs::builtin_interfaces::Time;
use manipulator_msgs::geometry_msgs::{PoseStamped, Twist, TwistStamped, WrenchStamped};
use manipulator_msgs::manipulator_msgs::{
    CartesianReference, ForceGoal, ForceStatus, Goal, GoalStatus, JointReference, NodeStatus,
};
use manipulator_msgs::sensor_msgs::JointState;
use manipulator_msgs::std_msgs::{Float64, Header};
use serde::de::DeserializeOwned;
use serde::Serialize;

thread_local! {
    static LIVE: Cell<isize> = const { Cell::new(0) };
    static PEAK: Cell<isize> = const { Cell::new(0) };
}

struct Counting;

fn note(delta: isize) {
    let _ = LIVE.try_with(|l| {
        let now = l.get() + delta;
        l.set(now);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now)));
    });
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        note(layout.size() as isize);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        note(-(layout.size() as isize));
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        note(new_size as isize - layout.size() as isize);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Decodes `body` as `T` in both byte orders; the most bytes held at once.
fn decode_peak<T: DeserializeOwned>(body: &[u8]) -> isize {
    let before = LIVE.with(Cell::get);
    PEAK.with(|p| p.set(before));
    let _ = cdr_encoding::from_bytes::<T, LittleEndian>(body);
    let _ = cdr_encoding::from_bytes::<T, BigEndian>(body);
    PEAK.with(Cell::get) - before
}

type Decoder = (&'static str, fn(&[u8]) -> isize);

/// Every type a node subscribes to (nodes/*/src/main.rs), and the /clock time of ros2-client.
const TYPES: &[Decoder] = &[
    ("JointState", decode_peak::<JointState>),
    ("JointReference", decode_peak::<JointReference>),
    ("CartesianReference", decode_peak::<CartesianReference>),
    ("Twist", decode_peak::<Twist>),
    ("TwistStamped", decode_peak::<TwistStamped>),
    ("WrenchStamped", decode_peak::<WrenchStamped>),
    ("PoseStamped", decode_peak::<PoseStamped>),
    ("Goal", decode_peak::<Goal>),
    ("ForceGoal", decode_peak::<ForceGoal>),
    ("ForceStatus", decode_peak::<ForceStatus>),
    ("GoalStatus", decode_peak::<GoalStatus>),
    ("NodeStatus", decode_peak::<NodeStatus>),
    ("Float64", decode_peak::<Float64>),
    ("Time", decode_peak::<Time>),
];

fn bound(input: &[u8]) -> isize {
    // A String or Vec holds at most the input's bytes (f64s: 8 per element), and serde's
    // Vec grows by doubling: 4x the input and a page cover every decode of honest input.
    4 * input.len() as isize + 4096
}

fn encode<T: Serialize>(sample: &T) -> Vec<u8> {
    cdr_encoding::to_vec::<T, LittleEndian>(sample).expect("encodes")
}

/// DATA payloads (the CDR body after the 4-byte encapsulation) of the RTPS corpus.
fn corpus() -> Vec<Vec<u8>> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../vendor/rustdds/fuzz/corpus/rtps");
    let mut out = Vec::new();
    for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("no corpus at {dir:?}: {e}")) {
        let d = std::fs::read(entry.unwrap().path()).unwrap();
        let mut off = 20;
        while off + 4 <= d.len() {
            let le = d[off + 1] & 1 == 1;
            let n = if le {
                u16::from_le_bytes([d[off + 2], d[off + 3]])
            } else {
                u16::from_be_bytes([d[off + 2], d[off + 3]])
            } as usize;
            let end = if n == 0 { d.len() } else { (off + 4 + n).min(d.len()) };
            // DATA: extraFlags, octetsToInlineQos, readerId, writerId, writerSN, then the
            // payload (no inline QoS in the suite's samples); CDR_LE/CDR_BE only.
            if d[off] == 0x15
                && d[off + 1] & 0x02 == 0
                && end >= off + 28
                && matches!(d[off + 24..off + 26], [0, 0] | [0, 1])
            {
                out.push(d[off + 28..end].to_vec());
            }
            off = end;
        }
    }
    let header = Header { stamp: Time { sec: 1, nanosec: 2 }, frame_id: "base_link".into() };
    out.push(encode(&JointState {
        header: header.clone(),
        name: vec!["joint1".into(), "joint2".into()],
        position: vec![0.1, 0.2],
        velocity: vec![0.0; 2],
        effort: vec![0.0; 2],
    }));
    out.push(encode(&PoseStamped { header, ..Default::default() }));
    out.push(encode(&Goal::default()));
    out.push(encode(&ForceGoal::default()));
    out.push(encode(&NodeStatus::default()));
    out.push(encode(&JointReference::default()));
    out.push(encode(&CartesianReference::default()));
    out
}

fn check(input: &[u8]) {
    for (name, decode) in TYPES {
        let peak = decode(input);
        assert!(
            peak <= bound(input),
            "decoding {} bytes as {name} held {peak} bytes at once (bound {}): {}",
            input.len(),
            bound(input),
            input.iter().map(|b| format!("{b:02x}")).collect::<String>()
        );
    }
}

#[test]
fn replay_the_cdr_corpus() {
    let corpus = corpus();
    assert!(corpus.len() > 20, "{} seeds", corpus.len());
    let decoded_joint_states =
        corpus.iter().filter(|b| cdr_encoding::from_bytes::<JointState, LittleEndian>(b).is_ok()).count();
    assert!(decoded_joint_states > 0, "no seed is a JointState");
    // The accounting sees the decode's allocations (the check below is not vacuous).
    let long = encode(&JointState { name: vec!["j".repeat(5000)], ..Default::default() });
    assert!(decode_peak::<JointState>(&long) >= 5000);
    for input in &corpus {
        check(input);
    }
}

/// xorshift64*: the same seed gives the same inputs.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
}

fn mutate(rng: &mut Rng, seed: &[u8]) -> Vec<u8> {
    let mut d = seed.to_vec();
    for _ in 0..1 + rng.below(3) {
        if d.is_empty() {
            d.push(0);
        }
        match rng.below(4) {
            0 => {
                let i = rng.below(d.len());
                d[i] ^= 1 << rng.below(8);
            }
            1 => d.truncate(rng.below(d.len())),
            2 => {
                // A length or count word: huge, or just past what remains.
                let i = rng.below(d.len()) & !3;
                let v = [u32::MAX, 0x7FFF_FFFF, 0x1000_0000, d.len() as u32, 1 + rng.below(64) as u32][rng.below(5)];
                let b = if rng.below(2) == 0 { v.to_le_bytes() } else { v.to_be_bytes() };
                for (k, x) in b.into_iter().enumerate() {
                    if i + k < d.len() {
                        d[i + k] = x;
                    }
                }
            }
            _ => {
                let i = rng.below(d.len());
                let len = 1 + rng.below((d.len() - i).min(64));
                let part = d[i..i + len].to_vec();
                d.splice(i..i, part);
            }
        }
    }
    d
}

#[test]
fn fuzz_cdr_for_a_while() {
    let seconds: f64 = std::env::var("SUITE_FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let seed: u64 = std::env::var("SUITE_FUZZ_SEED").ok().and_then(|s| s.parse().ok()).unwrap_or(0x5EED_0031);
    if seconds > 0.0 {
        println!("fuzz_cdr: seed {seed}, {seconds} s");
    }
    let corpus = corpus();
    let mut rng = Rng(seed | 1);
    let (start, mut runs) = (Instant::now(), 0u64);
    while start.elapsed() < Duration::from_secs_f64(seconds) {
        let pick = rng.below(corpus.len());
        let input = mutate(&mut rng, &corpus[pick]);
        check(&input);
        runs += 1;
    }
    if seconds > 0.0 {
        println!("fuzz_cdr: {runs} inputs x {} types in {:.1} s", TYPES.len(), start.elapsed().as_secs_f64());
    }
}
