use ddc_studio::*;
#[test]
fn dev() {
    for preset in [Preset::Tiny, Preset::Demo] {
        let t0 = std::time::Instant::now();
        let ch = procedural_character(preset, 1);
        println!(
            "{preset:?}: v {} f {} build {:?}",
            ch.mesh.positions.len(),
            ch.mesh.faces.len(),
            t0.elapsed()
        );
        let rig = rig::build_rig();
        let (train, test) = motions::library(preset);
        let garment = ch.garment();
        let p = cloth::ClothParams {
            substeps: preset.params().substeps,
            ..Default::default()
        };
        for spec in train.iter().chain(&test) {
            let m = motions::generate(&rig, spec, 1);
            let t0 = std::time::Instant::now();
            let gt = dynamics::simulate(&ch, &m, &p);
            let (mean, p95) = dynamics::mean_p95(&gt.garment_deviations(&garment));
            let sr = gt
                .stretch_residual
                .iter()
                .map(|x| x.1)
                .fold(0.0f32, f32::max);
            let pen = gt.max_penetration.iter().copied().fold(0.0f32, f32::max);
            println!(
                "  {:14} dev mean {:.3} p95 {:.3} stretch max {:.3} pen {:.4} {:?}",
                spec.name,
                mean,
                p95,
                sr,
                pen,
                t0.elapsed()
            );
        }
    }
}
#[test]
fn pic() {
    let ch = procedural_character(Preset::Demo, 1);
    let (cams, _) = cameras::dome(14, 2, 256, 1);
    let lights = cameras::lights(14, 1);
    let tex = render::float_texture(&ch.texture);
    let rig = rig::build_rig();
    let (_, test) = motions::library(Preset::Demo);
    let m = motions::generate(&rig, &test[2], 1);
    let gt = dynamics::simulate(&ch, &m, &Default::default());
    let adj = ch.mesh.adjacency();
    for (fi, f) in [0usize, 40].iter().enumerate() {
        let pos = &gt.frames[*f];
        let nrm = ch.mesh.vertex_normals(pos);
        let occ = render::fold_occlusion(&adj, pos, &nrm, &ch.garment());
        let scene = render::Scene {
            mesh: &ch.mesh,
            positions: pos,
            normals: &nrm,
            occlusion: &occ,
            texture: &tex,
        };
        for c in [0usize, 3, 12] {
            let (rgb, mask) = render::film(&cams[c], &scene, &lights[c], 2);
            rgb.save(format!("/tmp/h7_c{c}_f{fi}.png")).unwrap();
            if c == 0 {
                mask.save(format!("/tmp/h7_m{c}_f{fi}.png")).unwrap();
            }
        }
    }
    ch.texture.save("/tmp/h7_tex.png").unwrap();
}
