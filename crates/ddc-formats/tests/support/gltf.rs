//! A tiny skinned, textured, animated glTF (as GLB with its image in the BIN chunk, or as
//! JSON with a base64 buffer and an external image), for fuzz seeds and malformed cases.

/// A 2×2 RGBA PNG.
pub fn png_2x2() -> Vec<u8> {
    let img = image::RgbaImage::from_pixel(2, 2, image::Rgba([200, 100, 50, 255]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// Buffer views and accessors over one growing buffer.
#[derive(Default)]
pub struct Bin {
    /// The buffer.
    pub bytes: Vec<u8>,
    /// `bufferViews` entries (JSON).
    pub views: Vec<String>,
    /// `accessors` entries (JSON).
    pub accessors: Vec<String>,
}

impl Bin {
    /// Appends a buffer view over `bytes`; returns its index.
    pub fn view(&mut self, bytes: &[u8]) -> usize {
        while !self.bytes.len().is_multiple_of(4) {
            self.bytes.push(0);
        }
        let off = self.bytes.len();
        self.bytes.extend_from_slice(bytes);
        self.views.push(format!(
            r#"{{"buffer":0,"byteOffset":{off},"byteLength":{}}}"#,
            bytes.len()
        ));
        self.views.len() - 1
    }

    /// Appends a view and an accessor over `bytes`; returns the accessor index.
    pub fn push(&mut self, bytes: &[u8], comp: u32, count: usize, ty: &str, extra: &str) -> usize {
        let v = self.view(bytes);
        self.accessors.push(format!(
            r#"{{"bufferView":{v},"componentType":{comp},"count":{count},"type":"{ty}"{extra}}}"#
        ));
        self.accessors.len() - 1
    }

    /// An accessor of `f32`s, `width` per element.
    pub fn f32s(&mut self, v: &[f32], ty: &str, width: usize, extra: &str) -> usize {
        let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.push(&b, 5126, v.len() / width, ty, extra)
    }
}

/// Standard base64 with padding.
pub fn base64(b: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::new();
    for c in b.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// The document's JSON and its buffer; `image` is the `images[0]` entry.
fn document(image: impl FnOnce(&mut Bin) -> String, buffer_uri: Option<&str>) -> (String, Vec<u8>) {
    let mut b = Bin::default();
    let mm = r#","min":[0,0,0],"max":[1,1,0]"#;
    let pos = b.f32s(&[0., 0., 0., 1., 0., 0., 0., 1., 0.], "VEC3", 3, mm);
    let nrm = b.f32s(&[0., 0., 1., 0., 0., 1., 0., 0., 1.], "VEC3", 3, "");
    let uv = b.f32s(&[0., 0., 1., 0., 0., 1.], "VEC2", 2, "");
    let joints = b.push(&[0, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0], 5121, 3, "VEC4", "");
    let w = [1., 0., 0., 0., 0.5, 0.5, 0., 0., 1., 0., 0., 0.];
    let weights = b.f32s(&w, "VEC4", 4, "");
    let idx: Vec<u8> = [0u16, 1, 2].iter().flat_map(|x| x.to_le_bytes()).collect();
    let indices = b.push(&idx, 5123, 3, "SCALAR", "");
    let mut ibm = glam_identity();
    ibm.extend(glam_translation([0.0, -1.0, 0.0]));
    let ibm = b.f32s(&ibm, "MAT4", 16, "");
    let times = b.f32s(&[0.0, 0.5, 1.0], "SCALAR", 1, r#","min":[0],"max":[1]"#);
    let s = std::f32::consts::FRAC_1_SQRT_2;
    let rot = b.f32s(
        &[0., 0., 0., 1., 0., 0., 0.3826834, 0.9238795, 0., 0., s, s],
        "VEC4",
        4,
        "",
    );
    let tr = b.f32s(&[0., 0., 0., 0.1, 0., 0., 0.2, 0., 0.], "VEC3", 3, "");
    let image = image(&mut b);
    let uri = match buffer_uri {
        Some(u) => format!(r#","uri":"{u}""#),
        None => String::new(),
    };
    let json = format!(
        r#"{{"asset":{{"version":"2.0"}},"scene":0,"scenes":[{{"nodes":[0,2]}}],
"nodes":[{{"name":"root","children":[1]}},{{"name":"child","translation":[0,1,0]}},{{"name":"body","mesh":0,"skin":0}}],
"meshes":[{{"primitives":[{{"attributes":{{"POSITION":{pos},"NORMAL":{nrm},"TEXCOORD_0":{uv},"JOINTS_0":{joints},"WEIGHTS_0":{weights}}},"indices":{indices},"material":0}}]}}],
"skins":[{{"joints":[0,1],"inverseBindMatrices":{ibm}}}],
"materials":[{{"pbrMetallicRoughness":{{"baseColorTexture":{{"index":0}}}}}}],
"textures":[{{"source":0}}],"images":[{image}],
"animations":[{{"name":"bend","samplers":[{{"input":{times},"output":{rot},"interpolation":"LINEAR"}},{{"input":{times},"output":{tr},"interpolation":"STEP"}}],
"channels":[{{"sampler":0,"target":{{"node":1,"path":"rotation"}}}},{{"sampler":1,"target":{{"node":0,"path":"translation"}}}}]}}],
"accessors":[{}],"bufferViews":[{}],"buffers":[{{"byteLength":{}{uri}}}]}}"#,
        b.accessors.join(","),
        b.views.join(","),
        b.bytes.len(),
    );
    (json, b.bytes)
}

fn glam_identity() -> Vec<f32> {
    vec![
        1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1.,
    ]
}

fn glam_translation(t: [f32; 3]) -> Vec<f32> {
    let mut m = glam_identity();
    m[12..15].copy_from_slice(&t);
    m
}

/// The GLB: JSON chunk, BIN chunk holding every accessor and the PNG (image in a view).
pub fn tiny_glb() -> Vec<u8> {
    let (json, bin) = document(
        |b| {
            let v = b.view(&png_2x2());
            format!(r#"{{"bufferView":{v},"mimeType":"image/png"}}"#)
        },
        None,
    );
    glb(json.as_bytes(), &bin)
}

/// The JSON form: the buffer as a base64 data URI, the image the external file `image_uri`.
pub fn tiny_gltf_json(image_uri: &str) -> String {
    let (json, _) = document(|_| format!(r#"{{"uri":"{image_uri}"}}"#), None);
    // The buffer's content does not depend on the URI: build it once more with the data URI.
    let (_, bin) = document(|_| String::new(), None);
    let uri = format!("data:application/octet-stream;base64,{}", base64(&bin));
    json.replacen(
        &format!(r#""buffers":[{{"byteLength":{}}}]"#, bin.len()),
        &format!(
            r#""buffers":[{{"byteLength":{},"uri":"{uri}"}}]"#,
            bin.len()
        ),
        1,
    )
}

/// A GLB container around `json` and `bin` (each chunk padded to four bytes).
pub fn glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    let mut j = json.to_vec();
    while !j.len().is_multiple_of(4) {
        j.push(b' ');
    }
    let mut b = bin.to_vec();
    while !b.len().is_multiple_of(4) {
        b.push(0);
    }
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(j.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&j);
    out.extend_from_slice(&(b.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&b);
    out
}
