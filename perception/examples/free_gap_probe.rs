//! Walks a camera over a terrain file and prints every gap the elevation map holds at any
//! scan, against the file's true gaps: a check for gaps that range noise carves into solid
//! ground (issue 11).
//!
//! ```sh
//! cargo run --release -p footfall-perception --example free_gap_probe -- COURSE.toml [Z] [SEEDS]
//! ```

use footfall_model::terrain::Terrain;
use footfall_perception::{cast, Camera, ElevationMap, MapConfig, SensorPose};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!(
            "usage: free_gap_probe COURSE.toml [camera height m, default 1.0] [seeds, default 5]"
        );
        std::process::exit(2);
    };
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(2)
    });
    let truth = Terrain::from_toml_str(&text).unwrap_or_else(|e| {
        eprintln!("{path}: {e}");
        std::process::exit(2)
    });
    let z: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1.0);
    let seeds: u64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(5);
    let end = std::env::var("FGP_END")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(truth.profile.last().map(|p| p[0]).unwrap_or(10.0) - 3.0);
    let cam = Camera::default();
    let in_truth = |g: &[f64; 2]| {
        truth
            .gaps
            .iter()
            .any(|t| g[0] < t[1] + 0.03 && g[1] > t[0] - 0.03)
    };
    let mut false_gaps = 0;
    for seed in 1..=seeds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut map = ElevationMap::new(MapConfig::default());
        let mut x = -0.5;
        while x < end {
            let pose = SensorPose {
                x,
                z: truth.height(x) + z + 0.01 * (7.0 * x).sin(),
                pitch_rad: 0.03 * (5.0 * x).sin(),
            };
            let scan = cast(&truth, &pose, &cam, &mut rng);
            map.integrate(&scan, &pose, &cam);
            for g in map.gaps() {
                if !in_truth(&g) {
                    false_gaps += 1;
                    println!(
                        "seed {seed}: camera at {x:.3} m: gap [{:.3}, {:.3}] is not in the file",
                        g[0], g[1]
                    );
                }
            }
            x += 0.015;
        }
        let found: Vec<_> = map.gaps();
        println!("seed {seed}: final gaps {found:?}; true {:?}", truth.gaps);
    }
    println!("{false_gaps} scans held a gap the file does not have");
}
