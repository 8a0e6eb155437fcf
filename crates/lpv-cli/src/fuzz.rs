//! Fuzzing of the command line (issue 15), as a bounded property test that runs with the
//! workspace's tests: random argument lists, of the flags `lpv render` takes and of values
//! from the edges of each type (0, -1, huge, NaN, infinities, junk, lists of the wrong
//! length), go through clap and every check that runs before the scene loads, the GPU's limits
//! included. The properties: nothing panics, no case takes more than a few seconds, an error
//! of ours is one line, and settings that pass the checks also pass the renderer's own
//! validation. `LPV_FUZZ_SECONDS` sets the time per target (default 10); `LPV_FUZZ_SEED` the
//! first seed (default 0). A failing case prints its arguments; findings go to
//! [`REGRESSIONS`].

use crate::{check_render_args, Cli, Command};
use clap::Parser;
use lpv::context::GpuContext;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// Argument lists that once broke a check, kept so that they stay fixed.
const REGRESSIONS: &[&[&str]] = &[];

/// Seconds each fuzz target runs for, and its first seed.
pub(crate) fn budget() -> (Duration, u64) {
    let secs = std::env::var("LPV_FUZZ_SECONDS").ok().and_then(|s| s.parse::<f64>().ok()).unwrap_or(10.0);
    let seed = std::env::var("LPV_FUZZ_SEED").ok().and_then(|s| s.parse::<u64>().ok()).unwrap_or(0);
    (Duration::from_secs_f64(secs.max(0.0)), seed)
}

/// Aborts the process, naming the case, when one case runs longer than `limit` (a hang is a
/// finding too, and a test that hangs reports nothing). Tick the returned counter per case.
pub(crate) fn watchdog(name: &'static str, limit: Duration) -> Arc<AtomicU64> {
    let tick = Arc::new(AtomicU64::new(0));
    let seen = tick.clone();
    std::thread::spawn(move || {
        let (mut last, mut since) = (u64::MAX, Instant::now());
        loop {
            std::thread::sleep(Duration::from_millis(200));
            let now = seen.load(Ordering::Relaxed);
            if now == u64::MAX {
                return;
            }
            if now != last {
                (last, since) = (now, Instant::now());
            } else if since.elapsed() > limit {
                eprintln!("{name}: case {now} ran longer than {limit:?}: a hang");
                std::process::abort();
            }
        }
    });
    tick
}

/// A value from the edges of what a flag might be given.
fn value(rng: &mut StdRng) -> String {
    const EDGES: &[&str] = &[
        "0",
        "1",
        "-1",
        "2",
        "4",
        "16",
        "32",
        "0.5",
        "-0.5",
        "1e-30",
        "1e30",
        "3.4e38",
        "-3.4e38",
        "4096",
        "65536",
        "100000",
        "4294967295",
        "4294967296",
        "-4294967296",
        "18446744073709551616",
        "nan",
        "NaN",
        "inf",
        "-inf",
        "infinity",
        "",
        " ",
        ",",
        ",,",
        "1,",
        ",1",
        "a",
        "on",
        "off",
        "ON",
        "yes",
        "1,2",
        "1,2,3",
        "1,2,3,4",
        "1,2,3,4,5",
        "nan,0,0",
        "0,0,inf",
        "0,90",
        "0,-90",
        "0,91",
        "30,60,-1",
        "1e39,0,0",
        "0x10",
        "1_000",
        "+1",
        "--",
        "-",
        "é",
        "\u{0}",
        "💡",
    ];
    match rng.random_range(0..4) {
        0 => rng.random_range(-1000i64..100_000).to_string(),
        1 => format!("{}", f32::from_bits(rng.random::<u32>())),
        2 => (0..rng.random_range(1..5))
            .map(|_| format!("{:.3}", rng.random_range(-1e4f64..1e4)))
            .collect::<Vec<_>>()
            .join(","),
        _ => EDGES[rng.random_range(0..EDGES.len())].to_string(),
    }
}

/// Every flag of `lpv render` that takes a value, and those that take none.
const VALUED: &[&str] = &[
    "--eye",
    "--target",
    "--sun",
    "--camera",
    "--fov",
    "--preset",
    "--grid",
    "--iterations",
    "--propagation",
    "--transport",
    "--sweep-bins",
    "--temporal",
    "--lookup-offset",
    "--occlusion",
    "--occlusion-model",
    "--dampening",
    "--multiple-bounces",
    "--light-shift",
    "--max-cell",
    "--cascades",
    "--cascade-blend",
    "--cascade-shift",
    "--light-cache",
    "--vpl-budget",
    "--ssao",
    "--ssao-radius",
    "--ssgi",
    "--ssgi-radius",
    "--glossy",
    "--glossy-cells",
    "--fog",
    "--fog-albedo",
    "--fog-steps",
    "--probe",
    "--width",
    "--height",
    "--frames",
    "--exposure",
    "--debug",
];
const SCENES: &[&str] = &["cornell", "atrium", "thin-wall", "cornell-spot", "cornell-point", "nosuch", "missing.gltf"];

fn arguments(rng: &mut StdRng) -> Vec<String> {
    let mut args = vec!["lpv".to_string(), "render".to_string()];
    if rng.random_bool(0.9) {
        args.push(SCENES[rng.random_range(0..SCENES.len())].to_string());
    }
    for _ in 0..rng.random_range(0..8) {
        if rng.random_bool(0.05) {
            args.push(["--list-cameras", "--bogus", "-x", "--"][rng.random_range(0..4)].to_string());
            continue;
        }
        let flag = VALUED[rng.random_range(0..VALUED.len())];
        if rng.random_bool(0.5) {
            args.push(flag.to_string());
            args.push(value(rng));
        } else {
            args.push(format!("{flag}={}", value(rng)));
        }
    }
    args
}

/// One case: parse, then every check before the scene loads, then the GPU's limits. Whether
/// clap took the arguments.
fn case(ctx: &GpuContext, args: &[String]) -> bool {
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        // clap's own message: usage and hints over several lines, exit code 2.
        Err(e) => {
            assert!(!e.to_string().is_empty(), "{args:?}: empty clap error");
            return false;
        }
    };
    let Command::Render(a) = cli.command else { panic!("{args:?}: not parsed as render") };
    let checked = check_render_args(&a)
        .and_then(|_| a.view.check())
        .and_then(|_| a.technique.settings(a.width, a.height))
        .and_then(|s| s.check_limits(&ctx.device, 1).map(|_| s).map_err(Into::into));
    match checked {
        Ok(settings) => {
            assert!(settings.validate().is_ok(), "{args:?}: passed the checks, refused by validate");
            assert!(settings.width >= 1 && settings.height >= 1 && settings.lpv.grid_resolution >= 2, "{args:?}");
        }
        Err(e) => {
            let line = crate::one_line(&e);
            assert!(!line.contains('\n') && !line.is_empty(), "{args:?}: error not one line: {line:?}");
        }
    }
    true
}

#[test]
fn fuzz_render_arguments() {
    let ctx = GpuContext::new_headless(None, Some(wgpu::Backend::Vulkan)).expect("a Vulkan adapter (lavapipe here)");
    for r in REGRESSIONS {
        let args: Vec<String> = std::iter::once("lpv").chain(r.iter().copied()).map(String::from).collect();
        let _ = case(&ctx, &args);
    }
    let (budget, seed) = budget();
    let tick = watchdog("fuzz_render_arguments", Duration::from_secs(20));
    let start = Instant::now();
    let (mut n, mut parsed) = (0u64, 0u64);
    while start.elapsed() < budget || n < 200 {
        let mut rng = StdRng::seed_from_u64(seed.wrapping_add(n));
        let args = arguments(&mut rng);
        tick.store(n, Ordering::Relaxed);
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| case(&ctx, &args)));
        let Ok(took) = r else { panic!("seed {}: {args:?} panicked", seed.wrapping_add(n)) };
        parsed += took as u64;
        n += 1;
    }
    tick.store(u64::MAX, Ordering::Relaxed);
    eprintln!(
        "fuzz_render_arguments: {n} cases ({parsed} parsed) in {:.1} s, seeds {seed}..",
        start.elapsed().as_secs_f64()
    );
    assert!(parsed > n / 20, "too few cases got past clap ({parsed} of {n}): the generator is off");
}
