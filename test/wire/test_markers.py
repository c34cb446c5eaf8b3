"""Hull markers written straight to CDR, checked against rclpy's own serialisation of the messages."""

from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import MarkerArray

from cdpr_workspace.core.model import build_model
from cdpr_workspace.core.robot import load_robot
from cdpr_workspace.wire.markers import marker_specs, serialize_marker_array, to_message

from references import CONFIG


def test_serialised_markers_equal_rclpy_serialisation():
    """Our numpy CDR writer gives what rclpy makes from message objects (same length, same message;
    rclpy leaves its alignment padding uninitialised, so the padding bytes themselves may differ)."""
    empty = build_model(load_robot(CONFIG / "../test/data/robots/r7.yaml"), center=(9.0, 9.0, 9.0))
    cases = [(build_model(load_robot(CONFIG / n)), d) for n in ("ipanema1.yaml", "planar4.yaml") for d in (True, False)]
    for model, delete_all in cases + [(empty, False)]:
        specs = marker_specs(model, (0.2, 0.6, 1.0), 0.4, delete_all)
        ours = serialize_marker_array(specs, "world")
        reference = to_message(specs, "world")
        assert len(ours) == len(serialize_message(reference))
        assert deserialize_message(ours, MarkerArray) == deserialize_message(serialize_message(reference), MarkerArray)
