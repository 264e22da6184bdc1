//! An impaired cable for the network tests: forwards Ethernet frames both ways between two
//! interfaces, dropping each with probability `--loss` and delaying the rest by
//! `--delay-ms`, as a lossy, slow radio link would. (This machine's kernel has no netem.)
//!
//!     impair --a IFACE --b IFACE --loss 0.2 --delay-ms 200 [--seed N] [--watch TEXT]...
//!
//! Runs until killed. Frames keep their order in each direction. `IMPAIR_VERBOSE=1` prints
//! the first frames and every hundredth.
//!
//! `--loss-file FILE`: while FILE exists, the number in it is the loss instead of `--loss`
//! (read every 100 ms), so a test can degrade a link mid-run.
//!
//! Every 5 s each direction prints its watched counts (below), then the frames and bytes
//! offered to it and how many it lost, as `impair: IFACE -> IFACE: N frames, B bytes offered,
//! L lost`.
//!
//! `--watch TEXT` counts the frames offered to the cable (lost or not) whose bytes hold TEXT,
//! each way: Zenoh sends key expressions as plain text (in declarations, and in messages on
//! keys not declared), so a key that never crosses the cable never shows. The counts are
//! printed as `impair: watch "TEXT" IFACE -> IFACE: N frames (B bytes offered)`: the first
//! hits at once, later changes within half a second. `IMPAIR_DUMP=1` also prints the text
//! around the first hits (and every 200th), to tell which keys crossed.

use std::collections::VecDeque;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use pnet_datalink::{Channel, Config, DataLinkReceiver, DataLinkSender, NetworkInterface};

fn arg(args: &[String], name: &str) -> Option<String> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1).cloned())
}

fn interface(name: &str) -> anyhow::Result<NetworkInterface> {
    pnet_datalink::interfaces()
        .into_iter()
        .find(|i| i.name == name)
        .with_context(|| format!("no interface {name}"))
}

/// A small, seeded random stream (xorshift64*), so a run's losses are reproducible.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Frames waiting for their time, oldest first.
type Queue = Arc<(Mutex<VecDeque<(Instant, Vec<u8>)>>, Condvar)>;

/// The TCP segment a frame carries (ports and sequence number), if it is TCP over IPv4: a
/// segment sent again after a loss is the same segment.
fn tcp_segment(frame: &[u8]) -> Option<(u16, u16, u32)> {
    let be16 = |at: usize| Some(u16::from_be_bytes([*frame.get(at)?, *frame.get(at + 1)?]));
    if be16(12)? != 0x0800 || *frame.get(23)? != 6 {
        return None;
    }
    let tcp = 14 + usize::from(frame.get(14)? & 0x0f) * 4;
    let seq = u32::from_be_bytes(frame.get(tcp + 4..tcp + 8)?.try_into().ok()?);
    Some((be16(tcp)?, be16(tcp + 2)?, seq))
}

/// Counts the frames of one direction that hold each watched text, a segment sent again
/// after a loss once.
struct Watch {
    needles: Vec<Vec<u8>>,
    hits: Vec<u64>,
    /// The segments already counted, per text.
    counted: Vec<std::collections::HashSet<(u16, u16, u32)>>,
    bytes: u64,
    /// The end of the previous frame, so a text split across two segments is still seen.
    tail: Vec<u8>,
    /// Print the bytes around hits (`IMPAIR_DUMP`).
    dump: bool,
}

impl Watch {
    fn new(needles: &[String]) -> Self {
        Self {
            needles: needles.iter().map(|n| n.as_bytes().to_vec()).collect(),
            hits: vec![0; needles.len()],
            counted: vec![Default::default(); needles.len()],
            bytes: 0,
            tail: Vec::new(),
            dump: std::env::var_os("IMPAIR_DUMP").is_some(),
        }
    }

    /// Counts `frame`; true if a count changed.
    fn see(&mut self, frame: &[u8]) -> bool {
        self.bytes += frame.len() as u64;
        let mut window = std::mem::take(&mut self.tail);
        window.extend_from_slice(frame);
        let mut changed = false;
        let segment = tcp_segment(frame);
        for ((needle, hits), counted) in self
            .needles
            .iter()
            .zip(&mut self.hits)
            .zip(&mut self.counted)
        {
            let found = window
                .windows(needle.len().max(1))
                .position(|w| w == needle.as_slice());
            if let Some(at) = found
                && segment.is_none_or(|s| counted.insert(s))
            {
                *hits += 1;
                if self.dump && (*hits < 40 || hits.is_multiple_of(200)) {
                    let around = &window[at.saturating_sub(40)..(at + 60).min(window.len())];
                    let text = String::from_utf8_lossy(around).replace(char::is_control, ".");
                    eprintln!("impair: around a hit (segment {segment:?}): {text}");
                }
                changed = true;
            }
        }
        let keep = self
            .needles
            .iter()
            .map(Vec::len)
            .max()
            .unwrap_or(1)
            .saturating_sub(1);
        self.tail = window.split_off(window.len().saturating_sub(keep).min(window.len()));
        changed
    }

    fn report(&self, label: &str, needles: &[String]) {
        for (needle, hits) in needles.iter().zip(&self.hits) {
            eprintln!(
                "impair: watch {needle:?} {label}: {hits} frames ({} bytes offered)",
                self.bytes
            );
        }
    }
}

/// Forwards what `rx` receives to `tx`, impaired. Each interface has one socket for both
/// ways, so the kernel does not hand a socket back the frames it sent itself.
fn direction(
    mut rx: Box<dyn DataLinkReceiver>,
    mut tx: Box<dyn DataLinkSender>,
    label: String,
    loss: Arc<AtomicU64>,
    delay: Duration,
    seed: u64,
    needles: Vec<String>,
) -> anyhow::Result<()> {
    let queue: Queue = Arc::default();
    let sender = queue.clone();
    let name = label.clone();
    std::thread::spawn(move || {
        let (lock, ready) = &*sender;
        loop {
            let frame = {
                let Ok(mut q) = lock.lock() else { return };
                loop {
                    match q.front() {
                        Some((due, _)) if *due <= Instant::now() => break q.pop_front(),
                        Some((due, _)) => {
                            let wait = due.saturating_duration_since(Instant::now());
                            let Ok((g, _)) = ready.wait_timeout(q, wait) else {
                                return;
                            };
                            q = g;
                        }
                        None => {
                            let Ok(g) = ready.wait(q) else { return };
                            q = g;
                        }
                    }
                }
            };
            if let Some((_, frame)) = frame
                && let Some(Err(e)) = tx.send_to(&frame, None)
            {
                eprintln!("impair: {name}: {e}");
            }
        }
    });
    let mut rng = Rng(seed | 1);
    let (lock, ready) = &*queue;
    let verbose = std::env::var_os("IMPAIR_VERBOSE").is_some();
    let mut seen = 0u64;
    let mut watch = Watch::new(&needles);
    let (mut reported, mut dirty) = (Instant::now(), false);
    let (mut lost, mut totals) = (0u64, Instant::now());
    loop {
        let frame = rx.next().with_context(|| format!("reading ({label})"))?;
        seen += 1;
        if verbose && (seen < 5 || seen.is_multiple_of(100)) {
            eprintln!("impair: {label}: frame {seen}, {} bytes", frame.len());
        }
        if totals.elapsed() >= Duration::from_secs(5) {
            totals = Instant::now();
            watch.report(&label, &needles);
            eprintln!(
                "impair: {label}: {seen} frames, {} bytes offered, {lost} lost",
                watch.bytes
            );
        }
        // The first hits at once, later changes at most twice a second (printed with the next
        // frame after that, so the last count always shows).
        if watch.see(frame) {
            dirty = true;
        }
        if dirty
            && (watch.hits.iter().sum::<u64>() <= 3
                || reported.elapsed() >= Duration::from_millis(500))
        {
            dirty = false;
            reported = Instant::now();
            watch.report(&label, &needles);
        }
        if rng.unit() < f64::from_bits(loss.load(Ordering::Relaxed)) {
            lost += 1;
            continue;
        }
        let Ok(mut q) = lock.lock() else {
            bail!("queue lock")
        };
        q.push_back((Instant::now() + delay, frame.to_vec()));
        ready.notify_one();
    }
}

fn open(
    iface: &NetworkInterface,
) -> anyhow::Result<(Box<dyn DataLinkSender>, Box<dyn DataLinkReceiver>)> {
    let config = Config {
        promiscuous: true,
        ..Config::default()
    };
    match pnet_datalink::channel(iface, config)? {
        Channel::Ethernet(tx, rx) => Ok((tx, rx)),
        _ => bail!("{}: not an Ethernet channel", iface.name),
    }
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let a = interface(&arg(&args, "--a").context("--a IFACE")?)?;
    let b = interface(&arg(&args, "--b").context("--b IFACE")?)?;
    let loss: f64 = arg(&args, "--loss").map_or(Ok(0.0), |v| v.parse())?;
    let delay = Duration::from_millis(arg(&args, "--delay-ms").map_or(Ok(0), |v| v.parse())?);
    let seed: u64 = arg(&args, "--seed").map_or(Ok(1), |v| v.parse())?;
    let loss_now = Arc::new(AtomicU64::new(loss.to_bits()));
    if let Some(file) = arg(&args, "--loss-file") {
        let loss_now = loss_now.clone();
        std::thread::spawn(move || {
            let mut was = loss;
            loop {
                let now = std::fs::read_to_string(&file)
                    .ok()
                    .and_then(|t| t.trim().parse::<f64>().ok())
                    .filter(|l| (0.0..1.0).contains(l))
                    .unwrap_or(loss);
                if now != was {
                    eprintln!("impair: loss now {now}");
                    was = now;
                }
                loss_now.store(now.to_bits(), Ordering::Relaxed);
                std::thread::sleep(Duration::from_millis(100));
            }
        });
    }
    let needles: Vec<String> = args
        .windows(2)
        .filter(|w| w[0] == "--watch")
        .map(|w| w[1].clone())
        .collect();
    if !(0.0..1.0).contains(&loss) {
        bail!("--loss must be in [0, 1)");
    }
    eprintln!(
        "impair: {} <-> {}, loss {loss}, delay {delay:?}",
        a.name, b.name
    );
    let (tx_a, rx_a) = open(&a)?;
    let (tx_b, rx_b) = open(&b)?;
    let back_label = format!("{} -> {}", b.name, a.name);
    let back_needles = needles.clone();
    let back_loss = loss_now.clone();
    let back = std::thread::spawn(move || {
        direction(
            rx_b,
            tx_a,
            back_label,
            back_loss,
            delay,
            seed.wrapping_mul(7),
            back_needles,
        )
    });
    direction(
        rx_a,
        tx_b,
        format!("{} -> {}", a.name, b.name),
        loss_now,
        delay,
        seed,
        needles,
    )?;
    back.join()
        .map_err(|_| anyhow::anyhow!("a direction panicked"))?
}
