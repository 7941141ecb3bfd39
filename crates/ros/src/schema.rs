//! Message definitions in the `ros2msg` form that rosbag2 stores beside
//! each topic of an MCAP file: the type's own fields, then each type it
//! uses once, after a line of 80 `=` and `MSG: package/Type`. Readers
//! (Foxglove, `ros2 bag`, `rosbags`, `mcap-ros2-support`) decode the CDR of
//! a topic from this text alone. The fields are those of ROS 2 Humble and
//! later; constants and comments are left out, as readers need neither.

/// One message type: its name as `package/Type`, its fields, and the
/// types its fields use.
struct Def {
    name: &'static str,
    fields: &'static str,
    uses: &'static [&'static str],
}

const DEFS: &[Def] = &[
    Def {
        name: "builtin_interfaces/Time",
        fields: "int32 sec\nuint32 nanosec\n",
        uses: &[],
    },
    Def {
        name: "builtin_interfaces/Duration",
        fields: "int32 sec\nuint32 nanosec\n",
        uses: &[],
    },
    Def {
        name: "std_msgs/Header",
        fields: "builtin_interfaces/Time stamp\nstring frame_id\n",
        uses: &["builtin_interfaces/Time"],
    },
    Def {
        name: "std_msgs/String",
        fields: "string data\n",
        uses: &[],
    },
    Def {
        name: "std_msgs/ColorRGBA",
        fields: "float32 r\nfloat32 g\nfloat32 b\nfloat32 a\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/Point",
        fields: "float64 x\nfloat64 y\nfloat64 z\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/Vector3",
        fields: "float64 x\nfloat64 y\nfloat64 z\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/Quaternion",
        fields: "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n",
        uses: &[],
    },
    Def {
        name: "geometry_msgs/Pose",
        fields: "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        uses: &["geometry_msgs/Point", "geometry_msgs/Quaternion"],
    },
    Def {
        name: "geometry_msgs/PoseWithCovariance",
        fields: "geometry_msgs/Pose pose\nfloat64[36] covariance\n",
        uses: &["geometry_msgs/Pose"],
    },
    Def {
        name: "geometry_msgs/Twist",
        fields: "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
        uses: &["geometry_msgs/Vector3"],
    },
    Def {
        name: "geometry_msgs/TwistWithCovariance",
        fields: "geometry_msgs/Twist twist\nfloat64[36] covariance\n",
        uses: &["geometry_msgs/Twist"],
    },
    Def {
        name: "geometry_msgs/Transform",
        fields: "geometry_msgs/Vector3 translation\ngeometry_msgs/Quaternion rotation\n",
        uses: &["geometry_msgs/Vector3", "geometry_msgs/Quaternion"],
    },
    Def {
        name: "geometry_msgs/TransformStamped",
        fields:
            "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/Transform transform\n",
        uses: &["std_msgs/Header", "geometry_msgs/Transform"],
    },
    Def {
        name: "nav_msgs/Odometry",
        fields: "std_msgs/Header header\nstring child_frame_id\n\
                 geometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
        uses: &[
            "std_msgs/Header",
            "geometry_msgs/PoseWithCovariance",
            "geometry_msgs/TwistWithCovariance",
        ],
    },
    Def {
        name: "tf2_msgs/TFMessage",
        fields: "geometry_msgs/TransformStamped[] transforms\n",
        uses: &["geometry_msgs/TransformStamped"],
    },
    Def {
        name: "sensor_msgs/CompressedImage",
        fields: "std_msgs/Header header\nstring format\nuint8[] data\n",
        uses: &["std_msgs/Header"],
    },
    Def {
        name: "visualization_msgs/UVCoordinate",
        fields: "float32 u\nfloat32 v\n",
        uses: &[],
    },
    Def {
        name: "visualization_msgs/MeshFile",
        fields: "string filename\nuint8[] data\n",
        uses: &[],
    },
    Def {
        name: "visualization_msgs/Marker",
        fields: "std_msgs/Header header\nstring ns\nint32 id\nint32 type\nint32 action\n\
                 geometry_msgs/Pose pose\ngeometry_msgs/Vector3 scale\nstd_msgs/ColorRGBA color\n\
                 builtin_interfaces/Duration lifetime\nbool frame_locked\n\
                 geometry_msgs/Point[] points\nstd_msgs/ColorRGBA[] colors\n\
                 string texture_resource\nsensor_msgs/CompressedImage texture\n\
                 visualization_msgs/UVCoordinate[] uv_coordinates\nstring text\n\
                 string mesh_resource\nvisualization_msgs/MeshFile mesh_file\n\
                 bool mesh_use_embedded_materials\n",
        uses: &[
            "std_msgs/Header",
            "geometry_msgs/Pose",
            "geometry_msgs/Vector3",
            "std_msgs/ColorRGBA",
            "builtin_interfaces/Duration",
            "geometry_msgs/Point",
            "sensor_msgs/CompressedImage",
            "visualization_msgs/UVCoordinate",
            "visualization_msgs/MeshFile",
        ],
    },
    Def {
        name: "visualization_msgs/MarkerArray",
        fields: "visualization_msgs/Marker[] markers\n",
        uses: &["visualization_msgs/Marker"],
    },
];

fn def(name: &str) -> Option<&'static Def> {
    DEFS.iter().find(|d| d.name == name)
}

/// The `ros2msg` definition of `ty` (`nav_msgs/msg/Odometry` or
/// `nav_msgs/Odometry`), or `None` for a type this crate does not write.
pub fn definition(ty: &str) -> Option<String> {
    let name = ty.replacen("/msg/", "/", 1);
    let top = def(&name)?;
    // Every type used, each once, in the order first met (depth first).
    let mut order: Vec<&'static Def> = Vec::new();
    let mut stack: Vec<&'static str> = top.uses.iter().rev().copied().collect();
    while let Some(n) = stack.pop() {
        if order.iter().any(|d| d.name == n) {
            continue;
        }
        let d = def(n)?;
        order.push(d);
        stack.extend(d.uses.iter().rev());
    }
    let mut text = top.fields.to_string();
    for d in order {
        text.push_str(&"=".repeat(80));
        text.push_str("\nMSG: ");
        text.push_str(d.name);
        text.push('\n');
        text.push_str(d.fields);
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_type_used_is_defined_once() {
        for d in DEFS {
            let text = definition(d.name).expect("defined");
            for u in d.uses {
                assert_eq!(
                    text.matches(&format!("MSG: {u}\n")).count(),
                    1,
                    "{u} in {}",
                    d.name
                );
            }
        }
        assert!(definition("nav_msgs/msg/Path").is_none());
    }

    #[test]
    fn odometry_names_its_nested_types_depth_first() {
        let text = definition("nav_msgs/msg/Odometry").unwrap_or_default();
        let names: Vec<&str> = text
            .lines()
            .filter_map(|l| l.strip_prefix("MSG: "))
            .collect();
        assert_eq!(
            names,
            [
                "std_msgs/Header",
                "builtin_interfaces/Time",
                "geometry_msgs/PoseWithCovariance",
                "geometry_msgs/Pose",
                "geometry_msgs/Point",
                "geometry_msgs/Quaternion",
                "geometry_msgs/TwistWithCovariance",
                "geometry_msgs/Twist",
                "geometry_msgs/Vector3",
            ]
        );
    }
}
