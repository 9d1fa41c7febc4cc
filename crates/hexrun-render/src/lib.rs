//! hexrun-render: a fast headless side view of the hexrun runner, drawn with tiny-skia from
//! hexrun-core's geometry. No physics here: every position comes from the engine.
//!
//! A frame shows the body, the six legs as springs from hip to foot (the left tripod LF, RM, LH in
//! front, the right one behind it; stance legs solid, swing legs dashed, slipping feet ringed
//! with an arrow along their slide), the ground with its steps and distance marks, the terrain
//! scan points, a push as an arrow into the COM while it acts, and an overlay (t, ẋ, the
//! feedforward pattern in force, a label, the failure if the body fell). The camera follows the
//! body in x and z, so the frame is filled with the runner, not with sky. Pixels depend only on
//! the state drawn: the same state gives the same bytes.
//!
//! ```
//! use hexrun_core::{BodyState, ModelParams, Simulator};
//! use hexrun_render::{Overlay, Renderer};
//! let mut sim = Simulator::new(ModelParams::default()).unwrap();
//! sim.reset(BodyState { z: 1.05, xd: 0.9, ..Default::default() }, 2.5);
//! let mut r = Renderer::new(480, 480).unwrap();
//! r.draw(&sim, &Overlay::default());
//! let mut rgb = vec![0u8; 480 * 480 * 3];
//! r.write_rgb(&mut rgb);
//! ```
#![warn(missing_docs)]

use font8x8::UnicodeFonts;
use hexrun_core::{BodyState, Contact, Feedforward, Frame, Leg, ModelParams, Simulator, Terrain, NUM_LEGS};
use nalgebra::Vector2;
use std::fmt;
use std::fmt::Write as _;
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, PremultipliedColorU8, Stroke,
    StrokeDash, Transform,
};

/// An sRGB colour.
pub type Rgb = [u8; 3];

/// Colours of the left tripod (LF, RM, LH) and the right tripod (RF, LM, RH).
pub const TRIPOD_COLOURS: [Rgb; 2] = [[0x1f, 0x77, 0xb4], [0xff, 0x7f, 0x0e]];
/// The sky (background).
pub const SKY: Rgb = [0xf4, 0xf6, 0xfa];
/// The ground below the surface.
pub const GROUND: Rgb = [0xa8, 0x94, 0x7f];
/// The ground's surface line.
pub const SURFACE: Rgb = [0x4d, 0x40, 0x36];
/// The terrain scan points.
pub const SCAN: Rgb = [0x2c, 0xa0, 0x2c];
/// Slipping feet.
pub const SLIP: Rgb = [0xd6, 0x27, 0x28];
/// Push arrows.
pub const PUSH: Rgb = [0x94, 0x1f, 0xb4];
/// The body.
pub const BODY: Rgb = [0x33, 0x33, 0x33];
/// Overlay text.
pub const TEXT: Rgb = [0x22, 0x22, 0x22];

/// The least view (÷ h0), width and height: the body, its legs and the ground under them. The
/// frame's aspect ratio widens one of them.
pub const VIEW_MIN: (f64, f64) = (3.6, 2.3);
/// Top of the view above the COM (÷ h0) at the least height; of any extra height, a third goes
/// above (the overlay's room), the rest below (the ground's profile).
pub const VIEW_ABOVE: f64 = 0.75;
/// Where the COM sits across the view (fraction of the width from the left): more ground ahead.
pub const BODY_ACROSS: f64 = 0.45;
/// Smallest and largest frame side (pixels).
pub const SIZE_RANGE: (u32, u32) = (16, 4096);

/// Most bytes of RGB frames one call draws at once (2 GiB): more frames than this fit are refused
/// before anything is allocated ([`check_frames`]).
pub const MAX_FRAMES_BYTES: usize = 1 << 31;

/// Checks that `n` frames of `width`×`height` RGB fit in [`MAX_FRAMES_BYTES`]; returns their
/// size in bytes, or a message with the numbers.
pub fn check_frames(n: usize, width: u32, height: u32) -> Result<usize, String> {
    let frame = width as usize * height as usize * 3;
    match n.checked_mul(frame) {
        Some(bytes) if bytes <= MAX_FRAMES_BYTES => Ok(bytes),
        _ => Err(format!(
            "{n} frames of {width}x{height} RGB are {:.3e} bytes, more than the {MAX_FRAMES_BYTES} bytes one call may \
             draw (at most {} frames at this size): lower render_fps or the frame size, or render more often",
            n as f64 * frame as f64,
            MAX_FRAMES_BYTES / frame.max(1)
        )),
    }
}

/// What a frame shows besides the engine's state: parts of the task the engine does not know.
#[derive(Clone, Copy, Debug, Default)]
pub struct Overlay<'a> {
    /// A title drawn at the top right (e.g. "paper gait"); empty for none.
    pub label: &'a str,
    /// Offsets ahead of the COM where the observation samples the ground (÷ h0): drawn as dots.
    pub scan: &'a [f64],
}

/// A frame size out of [`SIZE_RANGE`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SizeError {
    /// Requested width.
    pub width: u32,
    /// Requested height.
    pub height: u32,
}

impl fmt::Display for SizeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (lo, hi) = SIZE_RANGE;
        write!(f, "width and height must be in [{lo}, {hi}] pixels, got {}×{}", self.width, self.height)
    }
}

impl std::error::Error for SizeError {}

/// The map from world coordinates (÷ h0) to pixels of the last frame drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// World x at the left edge.
    pub x_left: f64,
    /// World z at the top edge.
    pub z_top: f64,
    /// Pixels per h0.
    pub scale: f64,
}

impl Camera {
    /// The camera framing a body at (x, z) in a `width`×`height` frame.
    pub fn framing(x: f64, z: f64, width: u32, height: u32) -> Self {
        let (w, h) = (f64::from(width), f64::from(height));
        let scale = (w / VIEW_MIN.0).min(h / VIEW_MIN.1);
        let extra = h / scale - VIEW_MIN.1;
        Camera { x_left: x - BODY_ACROSS * w / scale, z_top: z + VIEW_ABOVE + extra / 3.0, scale }
    }
    /// Pixel coordinates (x right, y down; pixel centres at +0.5) of a world point.
    pub fn to_pixel(&self, x: f64, z: f64) -> (f64, f64) {
        ((x - self.x_left) * self.scale, (self.z_top - z) * self.scale)
    }
    fn px(&self, p: Vector2<f64>) -> (f32, f32) {
        let (x, y) = self.to_pixel(p.x, p.y);
        (x as f32, y as f32)
    }
    /// World x at pixel column `u`.
    fn world_x(&self, u: f64) -> f64 {
        self.x_left + u / self.scale
    }
}

/// What is drawn of one state.
struct Pose {
    t: f64,
    body: BodyState,
    hips: [Vector2<f64>; NUM_LEGS],
    feet: [Vector2<f64>; NUM_LEGS],
    contact: [Contact; NUM_LEGS],
    ff: Feedforward,
    ext_force: Vector2<f64>,
    failure: Option<&'static str>,
}

impl Pose {
    fn of(sim: &Simulator, ext_force: Vector2<f64>, failure: Option<&'static str>) -> Self {
        Pose {
            t: sim.time(),
            body: sim.body(),
            hips: sim.hip_positions(),
            feet: sim.foot_positions(),
            contact: sim.contacts(),
            ff: sim.state().feedforward,
            ext_force,
            failure,
        }
    }
}

/// Draws frames into its own pixel buffer (RGBA, opaque), reused from frame to frame.
pub struct Renderer {
    pixmap: Pixmap,
    camera: Camera,
    /// Holds a recorded state to read its geometry (the engine's own hip and foot read-outs).
    scratch: Option<Simulator>,
    text: String,
}

impl fmt::Debug for Renderer {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Renderer").field("width", &self.width()).field("height", &self.height()).finish()
    }
}

fn paint(c: Rgb, alpha: f32) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(Color::from_rgba8(c[0], c[1], c[2], (alpha * 255.0).round() as u8));
    p.anti_alias = true;
    p
}

fn stroke(width: f32) -> Stroke {
    Stroke { width, line_cap: LineCap::Round, line_join: LineJoin::Round, ..Stroke::default() }
}

/// Whether two parameter sets differ only in their feedforward pattern.
fn same_body(a: &ModelParams, b: &ModelParams) -> bool {
    let mut a = *a;
    a.set_feedforward(&b.feedforward());
    a == *b
}

/// The ground's surface between x0 and x1 as a polyline (vertical risers at step edges).
fn surface(terrain: &Terrain, x0: f64, x1: f64, out: &mut Vec<(f64, f64)>) {
    out.clear();
    out.push((x0, terrain.height(x0)));
    match terrain {
        Terrain::Flat => {}
        Terrain::Steps { edges, heights } => {
            let k0 = edges.partition_point(|&e| e <= x0);
            for k in k0..edges.len() {
                let e = edges[k];
                if e >= x1 {
                    break;
                }
                out.push((e, if k == 0 { 0.0 } else { heights[k - 1] }));
                out.push((e, heights[k]));
            }
        }
        Terrain::Profile { xs, .. } => {
            for &x in xs.iter().filter(|&&x| x > x0 && x < x1) {
                out.push((x, terrain.height(x)));
            }
        }
    }
    out.push((x1, terrain.height(x1)));
}

/// A spring from p to q: straight ends, `teeth` zigzags of half width `w` in the middle half.
fn spring(cam: &Camera, p: Vector2<f64>, q: Vector2<f64>, teeth: usize, w: f64) -> Option<Path> {
    let d = q - p;
    let len = d.norm();
    let mut pb = PathBuilder::new();
    let (x, y) = cam.px(p);
    pb.move_to(x, y);
    if len > 1e-9 {
        let u = d / len;
        let n = Vector2::new(-u.y, u.x);
        let a = p + u * (0.25 * len);
        let (x, y) = cam.px(a);
        pb.line_to(x, y);
        let k = 2 * teeth;
        for j in 1..k {
            let s = 0.25 + 0.5 * j as f64 / k as f64;
            let side = if j % 2 == 1 { w } else { -w };
            let (x, y) = cam.px(p + u * (s * len) + n * side);
            pb.line_to(x, y);
        }
        let (x, y) = cam.px(p + u * (0.75 * len));
        pb.line_to(x, y);
    }
    let (x, y) = cam.px(q);
    pb.line_to(x, y);
    pb.finish()
}

fn segment(cam: &Camera, a: Vector2<f64>, b: Vector2<f64>) -> Option<Path> {
    let mut pb = PathBuilder::new();
    let (x, y) = cam.px(a);
    pb.move_to(x, y);
    let (x, y) = cam.px(b);
    pb.line_to(x, y);
    pb.finish()
}

fn circle(cam: &Camera, c: Vector2<f64>, r: f64) -> Option<Path> {
    let (x, y) = cam.px(c);
    PathBuilder::from_circle(x, y, (r * cam.scale).max(1.0) as f32)
}

/// An arrow from `tail` to `tip` with a filled head of length `head` (world units).
fn arrow(pixmap: &mut Pixmap, cam: &Camera, tail: Vector2<f64>, tip: Vector2<f64>, head: f64, colour: Rgb) {
    let d = tip - tail;
    let len = d.norm();
    if len < 1e-9 {
        return;
    }
    let u = d / len;
    let n = Vector2::new(-u.y, u.x);
    let base = tip - u * head.min(len);
    let width = (0.018 * cam.scale).max(1.5) as f32;
    if let Some(p) = segment(cam, tail, base) {
        pixmap.stroke_path(&p, &paint(colour, 1.0), &stroke(width), Transform::identity(), None);
    }
    let mut pb = PathBuilder::new();
    let (x, y) = cam.px(tip);
    pb.move_to(x, y);
    let (x, y) = cam.px(base + n * (0.45 * head));
    pb.line_to(x, y);
    let (x, y) = cam.px(base - n * (0.45 * head));
    pb.line_to(x, y);
    pb.close();
    if let Some(p) = pb.finish() {
        pixmap.fill_path(&p, &paint(colour, 1.0), FillRule::Winding, Transform::identity(), None);
    }
}

/// The 8×8 glyph of a character (bit k of row r is pixel (k, r)); ẋ is x with a dot.
fn glyph(c: char) -> [u8; 8] {
    if c == 'ẋ' {
        let mut g = font8x8::BASIC_FONTS.get('x').unwrap_or([0; 8]);
        g[0] |= 0b0000_1000;
        return g;
    }
    font8x8::BASIC_FONTS
        .get(c)
        .or_else(|| font8x8::GREEK_FONTS.get(c))
        .or_else(|| font8x8::LATIN_FONTS.get(c))
        .unwrap_or_else(|| font8x8::BASIC_FONTS.get('?').unwrap_or([0; 8]))
}

/// Writes `text` with its top-left corner at pixel (x, y), each font pixel `scale`×`scale`.
fn draw_text(pixmap: &mut Pixmap, text: &str, x: i64, y: i64, scale: i64, colour: Rgb) {
    let (w, h) = (i64::from(pixmap.width()), i64::from(pixmap.height()));
    let c = PremultipliedColorU8::from_rgba(colour[0], colour[1], colour[2], 255).expect("opaque");
    let pixels = pixmap.pixels_mut();
    for (k, ch) in text.chars().enumerate() {
        let g = glyph(ch);
        let x0 = x + 8 * scale * k as i64;
        for (r, bits) in g.iter().enumerate() {
            for b in 0..8 {
                if bits & (1 << b) == 0 {
                    continue;
                }
                for dy in 0..scale {
                    let py = y + r as i64 * scale + dy;
                    if py < 0 || py >= h {
                        continue;
                    }
                    for dx in 0..scale {
                        let px = x0 + b * scale + dx;
                        if px >= 0 && px < w {
                            pixels[(py * w + px) as usize] = c;
                        }
                    }
                }
            }
        }
    }
}

impl Renderer {
    /// A renderer of `width`×`height` frames (each in [`SIZE_RANGE`]).
    pub fn new(width: u32, height: u32) -> Result<Self, SizeError> {
        let (lo, hi) = SIZE_RANGE;
        let err = SizeError { width, height };
        if !(lo..=hi).contains(&width) || !(lo..=hi).contains(&height) {
            return Err(err);
        }
        let pixmap = Pixmap::new(width, height).ok_or(err)?;
        Ok(Renderer {
            pixmap,
            camera: Camera::framing(0.0, 1.0, width, height),
            scratch: None,
            text: String::new(),
        })
    }

    /// Frame width (pixels).
    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }
    /// Frame height (pixels).
    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }
    /// The camera of the last frame drawn.
    pub fn camera(&self) -> Camera {
        self.camera
    }
    /// The last frame, RGBA (opaque), row by row.
    pub fn rgba(&self) -> &[u8] {
        self.pixmap.data()
    }
    /// Writes the last frame as RGB (row by row) into `out` (length width × height × 3).
    pub fn write_rgb(&self, out: &mut [u8]) {
        // Four pixels (16 bytes, RGBA) to 12 bytes (RGB) at a time, as fixed-size arrays (no
        // bounds checks; the compiler vectorises the shuffle).
        let src = self.pixmap.data();
        let mut o4 = out.chunks_exact_mut(12);
        let mut p4 = src.chunks_exact(16);
        for (o, p) in (&mut o4).zip(&mut p4) {
            let p: &[u8; 16] = p.try_into().expect("16 bytes");
            let o: &mut [u8; 12] = o.try_into().expect("12 bytes");
            for k in 0..4 {
                o[3 * k] = p[4 * k];
                o[3 * k + 1] = p[4 * k + 1];
                o[3 * k + 2] = p[4 * k + 2];
            }
        }
        for (o, p) in o4.into_remainder().chunks_exact_mut(3).zip(p4.remainder().chunks_exact(4)) {
            o.copy_from_slice(&p[..3]);
        }
    }

    /// Draws the simulator's current state.
    pub fn draw(&mut self, sim: &Simulator, overlay: &Overlay<'_>) {
        let f = sim.frame();
        let pose = Pose::of(sim, f.ext_force, sim.failure().map(|f| f.reason()));
        self.paint(&pose, sim.terrain(), overlay);
    }

    /// Draws a frame recorded by `sim` ([`Simulator::take_frames`]) on its terrain.
    pub fn draw_frame(&mut self, sim: &Simulator, frame: &Frame, overlay: &Overlay<'_>) {
        let fresh = match &self.scratch {
            Some(s) => !same_body(s.params(), sim.params()),
            None => true,
        };
        if fresh {
            self.scratch = Simulator::with_config(*sim.params(), Terrain::Flat, Default::default()).ok();
        }
        let Some(scratch) = self.scratch.as_mut() else { return self.draw(sim, overlay) };
        scratch.restore(&frame.state);
        // The scratch engine stands on flat ground: only the failure recorded counts.
        let pose = Pose::of(scratch, frame.ext_force, frame.state.failure.map(|f| f.reason()));
        self.paint(&pose, sim.terrain(), overlay);
    }

    fn paint(&mut self, pose: &Pose, terrain: &Terrain, overlay: &Overlay<'_>) {
        let (w, h) = (self.pixmap.width(), self.pixmap.height());
        let b = pose.body;
        let cam = Camera::framing(b.x, b.z, w, h);
        self.camera = cam;
        let s = cam.scale;
        let px = |v: f64, min: f64| (v * s).max(min) as f32;
        let pixmap = &mut self.pixmap;
        pixmap.fill(Color::from_rgba8(SKY[0], SKY[1], SKY[2], 255));
        let id = Transform::identity();

        // Ground: the surface polyline closed below the frame.
        let (x0, x1) = (cam.world_x(-4.0), cam.world_x(f64::from(w) + 4.0));
        let z_bottom = cam.z_top - f64::from(h) / s - 1.0;
        let mut pts = Vec::with_capacity(64);
        surface(terrain, x0, x1, &mut pts);
        let mut pb = PathBuilder::new();
        for (k, &(x, z)) in pts.iter().enumerate() {
            let (u, v) = cam.px(Vector2::new(x, z));
            if k == 0 {
                pb.move_to(u, v);
            } else {
                pb.line_to(u, v);
            }
        }
        let surface_path = pb.clone().finish();
        let v_bottom = f64::from(h) + 2.0;
        if matches!(terrain, Terrain::Profile { .. }) {
            let (u1, v1) = cam.px(Vector2::new(x1, z_bottom));
            let (u0, _) = cam.px(Vector2::new(x0, z_bottom));
            pb.line_to(u1, v1);
            pb.line_to(u0, v1);
            pb.close();
            if let Some(p) = pb.finish() {
                pixmap.fill_path(&p, &paint(GROUND, 1.0), FillRule::Winding, id, None);
            }
        } else {
            // Level pieces as rectangles (much faster than a path of this area). A piece reaches
            // 1 px under a higher neighbour, so that no seam shows where two edges meet.
            let pieces: Vec<(f64, f64, f64)> = pts
                .chunks_exact(2)
                .map(|c| {
                    (cam.to_pixel(c[0].0, 0.0).0, cam.to_pixel(c[1].0, 0.0).0, cam.to_pixel(0.0, c[0].1).1)
                })
                .collect();
            for (k, &(ua, ub, v)) in pieces.iter().enumerate() {
                let higher = |j: Option<&(f64, f64, f64)>| j.is_some_and(|n| n.2 < v);
                let ua = if k > 0 && higher(pieces.get(k - 1)) { ua - 1.0 } else { ua };
                let ub = if higher(pieces.get(k + 1)) { ub + 1.0 } else { ub };
                let (ua, ub) = (ua.max(-2.0), ub.min(f64::from(w) + 2.0));
                if let Some(r) = tiny_skia::Rect::from_ltrb(ua as f32, v as f32, ub as f32, v_bottom as f32) {
                    pixmap.fill_rect(r, &paint(GROUND, 1.0), id, None);
                }
            }
        }
        if let Some(p) = surface_path {
            let st = Stroke { width: px(0.012, 1.5), line_cap: LineCap::Butt, ..stroke(1.0) };
            pixmap.stroke_path(&p, &paint(SURFACE, 1.0), &st, id, None);
        }
        // Distance marks every 0.5 below the surface, numbered at whole units: the ground moves
        // past the tracking camera.
        let scale_text = i64::from((w.min(h) / 240).max(1));
        let mut marks = PathBuilder::new();
        let mut xm = (x0 * 2.0).ceil() / 2.0;
        while xm <= x1 {
            let zg = terrain.height(xm);
            let long = (xm - xm.round()).abs() < 1e-9;
            let depth = if long { 0.09 } else { 0.05 };
            let (u, v) = cam.px(Vector2::new(xm, zg));
            marks.move_to(u, v);
            marks.line_to(u, v + (depth * s) as f32);
            if long {
                self.text.clear();
                let _ = write!(self.text, "{}", xm.round() as i64);
                let tw = 8 * scale_text * self.text.chars().count() as i64;
                let ty = f64::from(v) + 0.11 * s;
                draw_text(pixmap, &self.text, i64::from(u as i32) - tw / 2, ty as i64, scale_text, SURFACE);
            }
            xm += 0.5;
        }
        if let Some(p) = marks.finish() {
            let st = Stroke { width: px(0.008, 1.0), line_cap: LineCap::Butt, ..stroke(1.0) };
            pixmap.stroke_path(&p, &paint(SURFACE, 1.0), &st, id, None);
        }
        // Terrain scan points.
        for &d in overlay.scan {
            let x = b.x + d;
            if let Some(p) = circle(&cam, Vector2::new(x, terrain.height(x)), 0.022) {
                pixmap.fill_path(&p, &paint(SCAN, 1.0), FillRule::Winding, id, None);
            }
        }
        // Legs: the right tripod (behind) first, then the left.
        let dash = StrokeDash::new(vec![px(0.045, 3.0), px(0.03, 2.0)], 0.0);
        for tripod in [1, 0] {
            for leg in Leg::ALL.iter().filter(|l| l.tripod() == tripod) {
                let i = leg.index();
                let colour = TRIPOD_COLOURS[tripod];
                let contact = pose.contact[i];
                let (hip, foot) = (pose.hips[i], pose.feet[i]);
                let Some(path) = spring(&cam, hip, foot, 6, 0.035) else { continue };
                if contact.in_stance() {
                    pixmap.stroke_path(&path, &paint(colour, 1.0), &stroke(px(0.02, 2.0)), id, None);
                    if let Some(c) = circle(&cam, foot, 0.03) {
                        pixmap.fill_path(&c, &paint(colour, 1.0), FillRule::Winding, id, None);
                    }
                } else {
                    let st = Stroke { dash: dash.clone(), line_cap: LineCap::Butt, ..stroke(px(0.013, 1.5)) };
                    pixmap.stroke_path(&path, &paint(colour, 0.75), &st, id, None);
                    if let Some(c) = circle(&cam, foot, 0.022) {
                        pixmap.fill_path(&c, &paint(SKY, 1.0), FillRule::Winding, id, None);
                        pixmap.stroke_path(&c, &paint(colour, 1.0), &stroke(px(0.01, 1.5)), id, None);
                    }
                }
                if let Contact::Slip { dir } = contact {
                    if let Some(c) = circle(&cam, foot, 0.06) {
                        pixmap.stroke_path(&c, &paint(SLIP, 1.0), &stroke(px(0.012, 1.5)), id, None);
                    }
                    let y = foot.y + 0.09;
                    let tail = Vector2::new(foot.x - 0.08 * f64::from(dir), y);
                    let tip = Vector2::new(foot.x + 0.08 * f64::from(dir), y);
                    arrow(pixmap, &cam, tail, tip, 0.06, SLIP);
                }
            }
        }
        // Body: the segment between the outermost hips, and the COM.
        let axis = Vector2::new(b.th.cos(), -b.th.sin());
        let com = Vector2::new(b.x, b.z);
        let along = |p: &Vector2<f64>| (p - com).dot(&axis);
        let front = pose.hips.iter().copied().fold(com, |m, p| if along(&p) > along(&m) { p } else { m });
        let hind = pose.hips.iter().copied().fold(com, |m, p| if along(&p) < along(&m) { p } else { m });
        if let Some(p) = segment(&cam, hind, front) {
            pixmap.stroke_path(&p, &paint(BODY, 1.0), &stroke(px(0.09, 4.0)), id, None);
        }
        if let Some(c) = circle(&cam, com, 0.022) {
            pixmap.fill_path(&c, &paint(SKY, 1.0), FillRule::Winding, id, None);
        }
        // A push acting now: an arrow into the COM along the force, longer for a stronger push.
        let f = pose.ext_force;
        let fm = f.norm();
        if fm > 0.0 {
            let u = f / fm;
            let len = 0.2 + 0.4 * fm.min(2.0);
            arrow(pixmap, &cam, com - u * (len + 0.05), com - u * 0.05, 0.08, PUSH);
        }
        // Overlay.
        let lh = 10 * scale_text;
        let (tx, ty) = (4 * scale_text, 4 * scale_text);
        let ff = &pose.ff;
        let lines = [
            format!("t {:.2}  ẋ {:.3}", pose.t, b.xd),
            format!("f {:.3}  φ0 {:.3}", ff.frequency, ff.phi0),
            format!("Δl0 {:+.3} {:+.3} {:+.3}", ff.delta_l0[0], ff.delta_l0[1], ff.delta_l0[2]),
            format!("Δθ0 {:+.3} {:+.3} {:+.3}", ff.delta_theta0[0], ff.delta_theta0[1], ff.delta_theta0[2]),
        ];
        for (k, line) in lines.iter().enumerate() {
            draw_text(pixmap, line, tx, ty + k as i64 * lh, scale_text, TEXT);
        }
        // The label and a fall at the top right, or under the overlay where they would overlap it.
        let widest = 8 * scale_text * lines.iter().map(|l| l.chars().count()).max().unwrap_or(0) as i64;
        let mut row = 0;
        let fell = pose.failure.map(|r| format!("fell: {r}"));
        for (msg, colour) in [(Some(overlay.label), TEXT), (fell.as_deref(), SLIP)] {
            let Some(msg) = msg.filter(|m| !m.is_empty()) else { continue };
            let lw = 8 * scale_text * msg.chars().count() as i64;
            let right = i64::from(w) - lw - tx;
            let (x, y) = if right > tx + widest + 8 * scale_text {
                (right, ty + row * lh)
            } else {
                (tx, ty + (lines.len() as i64 + row) * lh)
            };
            draw_text(pixmap, msg, x, y, scale_text, colour);
            row += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_batches_are_checked_before_allocating() {
        assert_eq!(check_frames(10, 16, 16), Ok(10 * 16 * 16 * 3));
        let e = check_frames(100_001, 4096, 4096).unwrap_err();
        assert!(e.contains("100001 frames of 4096x4096"), "{e}");
        assert!(check_frames(usize::MAX, 4096, 4096).is_err());
    }
}
