//! Scratch probe.
use graspmatch_core::{GridSpec, Gripper};
use graspmatch_geometry::{
    Mesh,
    dataset::{DatasetParams, build_object},
};
fn main() {
    let spec = GridSpec::zhang2011();
    for name in std::env::args().skip(1) {
        let mesh = Mesh::load(std::path::Path::new(&name), 1.0).expect("load");
        let t = std::time::Instant::now();
        let d = build_object(&mesh, &Gripper::pr2(), &spec, &DatasetParams::default(), 1)
            .expect("build");
        let good = d.samples.iter().filter(|s| s.quality.is_good()).count();
        let col = d.samples.iter().filter(|s| s.quality.energy < 0.0).count();
        let mp = mesh.mass_properties();
        println!(
            "{name}: {} samples, {good} good, {col} colliding, {} cand, poses {:?}, vol {:.2e} {:?} {:?}",
            d.samples.len(),
            d.candidates,
            d.pose_probabilities,
            mp.volume_m3,
            t.elapsed(),
            d.timings
        );
        let mut e: Vec<f32> = d.samples.iter().map(|s| s.quality.energy).collect();
        e.sort_by(|a, b| a.total_cmp(b));
        println!("  energies: {:?}", e.iter().step_by(10).collect::<Vec<_>>());
    }
}
