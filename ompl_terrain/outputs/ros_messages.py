"""The ROS 2 message definitions ``plan.mcap`` declares, in ROS 2's ``.msg`` syntax.

An MCAP file carries the full definition of each schema it uses (the type's fields, then
every type they name, each after a ``MSG:`` separator line), and the ``mcap-ros2-support``
writer encodes messages from that text; neither it nor ``mcap`` ships the standard
definitions, so the fields below are those of ROS 2's ``std_msgs``, ``builtin_interfaces``,
``geometry_msgs``, ``nav_msgs`` and ``tf2_msgs`` (Humble to Jazzy: unchanged), comments left
out. The tests compare them with an independent copy (rosbags' type store).
"""

from __future__ import annotations

FIELDS: dict[str, str] = {
    "builtin_interfaces/Time": "int32 sec\nuint32 nanosec",
    "std_msgs/Header": "builtin_interfaces/Time stamp\nstring frame_id",
    "geometry_msgs/Point": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Vector3": "float64 x\nfloat64 y\nfloat64 z",
    "geometry_msgs/Quaternion": "float64 x\nfloat64 y\nfloat64 z\nfloat64 w",
    "geometry_msgs/Pose": "geometry_msgs/Point position\ngeometry_msgs/Quaternion orientation",
    "geometry_msgs/PoseStamped": "std_msgs/Header header\ngeometry_msgs/Pose pose",
    "geometry_msgs/PoseWithCovariance": "geometry_msgs/Pose pose\nfloat64[36] covariance",
    "geometry_msgs/Twist": "geometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular",
    "geometry_msgs/TwistWithCovariance": "geometry_msgs/Twist twist\nfloat64[36] covariance",
    "geometry_msgs/Transform": ("geometry_msgs/Vector3 translation\n"
                                "geometry_msgs/Quaternion rotation"),
    "geometry_msgs/TransformStamped": ("std_msgs/Header header\nstring child_frame_id\n"
                                       "geometry_msgs/Transform transform"),
    "nav_msgs/Path": "std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses",
    "nav_msgs/Odometry": ("std_msgs/Header header\nstring child_frame_id\n"
                          "geometry_msgs/PoseWithCovariance pose\n"
                          "geometry_msgs/TwistWithCovariance twist"),
    "nav_msgs/MapMetaData": ("builtin_interfaces/Time map_load_time\nfloat32 resolution\n"
                             "uint32 width\nuint32 height\ngeometry_msgs/Pose origin"),
    "nav_msgs/OccupancyGrid": "std_msgs/Header header\nnav_msgs/MapMetaData info\nint8[] data",
    "tf2_msgs/TFMessage": "geometry_msgs/TransformStamped[] transforms",
}
"""Each type's fields, one ``TYPE NAME`` per line (``pkg/Name``, as the ``MSG:`` lines
spell them)."""

SEPARATOR = "=" * 80


def _named_types(fields: str) -> list[str]:
    """The message types (``pkg/Name``) a type's fields name, in order, arrays included."""
    return [line.split()[0].split("[")[0] for line in fields.splitlines()
            if "/" in line.split()[0]]


def msgdef(datatype: str) -> str:
    """The full definition of ``datatype`` (``pkg/msg/Name``) as MCAP's ``ros2msg`` schema
    encoding wants it: its fields, then each type it depends on (depth first, once)."""
    top = datatype.replace("/msg/", "/")
    if top not in FIELDS:
        raise KeyError(f"no definition of {datatype}")
    order: list[str] = []

    def visit(name: str) -> None:
        for dep in _named_types(FIELDS[name]):
            if dep not in order:
                order.append(dep)
                visit(dep)

    visit(top)
    parts = [FIELDS[top]] + [f"{SEPARATOR}\nMSG: {name}\n{FIELDS[name]}" for name in order]
    return "\n".join(parts) + "\n"
