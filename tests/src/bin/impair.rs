//! An impaired cable for the network tests: forwards Ethernet frames both ways between two
//! interfaces, dropping each with probability `--loss` and delaying the rest by
//! `--delay-ms`, as a lossy, slow radio link would. (This machine's kernel has no netem.)
//!
//!     impair --a IFACE --b IFACE --loss 0.2 --delay-ms 200 [--seed N]
//!
//! Runs until killed. Frames keep their order in each direction. `IMPAIR_VERBOSE=1` prints
//! the first frames and every hundredth.

use std::collections::VecDeque;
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

/// Forwards what `rx` receives to `tx`, impaired. Each interface has one socket for both
/// ways, so the kernel does not hand a socket back the frames it sent itself.
fn direction(
    mut rx: Box<dyn DataLinkReceiver>,
    mut tx: Box<dyn DataLinkSender>,
    label: String,
    loss: f64,
    delay: Duration,
    seed: u64,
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
    loop {
        let frame = rx.next().with_context(|| format!("reading ({label})"))?;
        seen += 1;
        if verbose && (seen < 5 || seen.is_multiple_of(100)) {
            eprintln!("impair: {label}: frame {seen}, {} bytes", frame.len());
        }
        if rng.unit() < loss {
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
    let back = std::thread::spawn(move || {
        direction(rx_b, tx_a, back_label, loss, delay, seed.wrapping_mul(7))
    });
    direction(
        rx_a,
        tx_b,
        format!("{} -> {}", a.name, b.name),
        loss,
        delay,
        seed,
    )?;
    back.join()
        .map_err(|_| anyhow::anyhow!("a direction panicked"))?
}
