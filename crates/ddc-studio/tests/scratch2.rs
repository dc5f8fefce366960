use ddc_studio::*;
#[test]
#[ignore]
fn demo_synth() {
    let out = std::path::Path::new("/tmp/h7_demo");
    let t0 = std::time::Instant::now();
    let r = synth(Preset::Demo, 1, out, true, &|_p| {}).unwrap();
    println!("demo synth {:?}", t0.elapsed());
    for m in &r.motions {
        println!("{:?}", m);
    }
    println!(
        "test dev {:?} v {} f {}",
        r.test_deviation, r.vertices, r.faces
    );
}
#[test]
fn tiny_synth() {
    let out = std::path::Path::new("/tmp/h7_tiny");
    let t0 = std::time::Instant::now();
    let r = synth(Preset::Tiny, 1, out, true, &|_p| {}).unwrap();
    println!("tiny synth {:?} v {}", t0.elapsed(), r.vertices);
}
