//! What a recorded run shows a ROS viewer besides odometry: where every
//! body is (`tf2_msgs/msg/TFMessage`), shapes to draw
//! (`visualization_msgs/msg/MarkerArray`) and text (`std_msgs/msg/String`).

use crate::cdr::Writer;

/// One transform of a `TFMessage`: `child` placed in `parent`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transform<'a> {
    /// Header stamp, seconds and nanoseconds.
    pub stamp: (i32, u32),
    /// The frame it is given in, e.g. `map`.
    pub parent: &'a str,
    /// The frame it places, e.g. `robot_3/base_footprint`.
    pub child: &'a str,
    /// Translation, m.
    pub translation: [f64; 3],
    /// Rotation quaternion x, y, z, w.
    pub rotation: [f64; 4],
}

/// A `tf2_msgs/msg/TFMessage` of `transforms`.
pub fn encode_tf(transforms: &[Transform<'_>]) -> Vec<u8> {
    let mut w = Writer::new();
    w.count(transforms.len());
    for t in transforms {
        w.header(t.stamp, t.parent);
        w.string(t.child);
        for v in t.translation.iter().chain(&t.rotation) {
            w.f64(*v);
        }
    }
    w.0
}

/// The shape a marker draws (`visualization_msgs/msg/Marker` `type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Shape {
    /// A box of `scale` sides.
    Cube = 1,
    /// An ellipsoid of `scale` diameters.
    Sphere = 2,
    /// A cylinder: `scale.x`, `scale.y` diameters, `scale.z` height.
    Cylinder = 3,
    /// Text at the pose, `scale.z` high.
    Text = 9,
}

/// What a marker message does with the marker of its `ns` and `id`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(i32)]
pub enum Action {
    /// Adds it, or replaces the one of the same `ns` and `id`.
    Add = 0,
    /// Removes it.
    Delete = 2,
}

/// One `visualization_msgs/msg/Marker`, the fields a run uses (the
/// rest are written empty).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker<'a> {
    /// Header stamp, seconds and nanoseconds.
    pub stamp: (i32, u32),
    /// The frame the pose is in.
    pub frame_id: &'a str,
    /// Namespace; with `id`, names the marker.
    pub ns: &'a str,
    /// Number within `ns`.
    pub id: i32,
    /// What it draws.
    pub shape: Shape,
    /// Add or delete.
    pub action: Action,
    /// Position, m.
    pub position: [f64; 3],
    /// Orientation quaternion x, y, z, w.
    pub orientation: [f64; 4],
    /// Size, m.
    pub scale: [f64; 3],
    /// Colour, red, green, blue and alpha in 0..1.
    pub color: [f32; 4],
    /// How long it stays, s; 0 is for ever.
    pub lifetime_s: f64,
    /// Whether it moves with its frame after it is drawn.
    pub frame_locked: bool,
    /// Text, for [`Shape::Text`].
    pub text: &'a str,
}

fn marker(w: &mut Writer, m: &Marker<'_>) {
    w.header(m.stamp, m.frame_id);
    w.string(m.ns);
    w.i32(m.id);
    w.i32(m.shape as i32);
    w.i32(m.action as i32);
    for v in m.position.iter().chain(&m.orientation).chain(&m.scale) {
        w.f64(*v);
    }
    for c in m.color {
        w.f32(c);
    }
    let (sec, nanosec) = crate::stamp_of(m.lifetime_s);
    w.i32(sec);
    w.u32(nanosec);
    w.bool(m.frame_locked);
    w.count(0); // points
    w.count(0); // colors
    w.string(""); // texture_resource
    w.header((0, 0), ""); // texture: header,
    w.string(""); // format,
    w.count(0); // data
    w.count(0); // uv_coordinates
    w.string(m.text);
    w.string(""); // mesh_resource
    w.string(""); // mesh_file: filename,
    w.count(0); // data
    w.bool(false); // mesh_use_embedded_materials
}

/// A `visualization_msgs/msg/MarkerArray` of `markers`.
pub fn encode_markers(markers: &[Marker<'_>]) -> Vec<u8> {
    let mut w = Writer::new();
    w.count(markers.len());
    for m in markers {
        marker(&mut w, m);
    }
    w.0
}

/// A `std_msgs/msg/String`.
pub fn encode_string(s: &str) -> Vec<u8> {
    let mut w = Writer::new();
    w.string(s);
    w.0
}
