"""``~/markers``: the live picture as a ``visualization_msgs/MarkerArray`` (for RViz or Foxglove)."""

from __future__ import annotations

from typing import Sequence
import zlib

from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from ..estimation.scene_view import SceneView, Shape

KINDS = {'line_strip': Marker.LINE_STRIP, 'line_list': Marker.LINE_LIST, 'arrow': Marker.ARROW}
#: Line widths (m) per namespace, and the arrow's shaft and head diameters.
WIDTHS = {'parts': 0.001, 'contacts': 0.003, 'cones': 0.0015}
ARROW = (0.002, 0.005, 0.008)


def marker_id(shape: Shape) -> int:
    """A stable id per (namespace, key): the same contact keeps its marker from one array to the next."""
    return zlib.crc32(f'{shape.name}/{shape.key}'.encode()) & 0x7FFFFFFF


def marker_array(view: SceneView, minimal: Sequence[bool], wrench: Sequence[float] | None, frame_id: str,
                 sec: int, nanosec: int) -> MarkerArray:
    """The markers of one result, in ``frame_id`` (the task frame)."""
    out = MarkerArray()
    clear = Marker(action=Marker.DELETEALL)   # the force arrow may be gone since the last array
    clear.header.frame_id = frame_id
    out.markers.append(clear)
    for shape in view.shapes(minimal, wrench):
        m = Marker(ns=shape.name, id=marker_id(shape), type=KINDS[shape.kind], action=Marker.ADD)
        m.header.frame_id = frame_id
        m.header.stamp.sec, m.header.stamp.nanosec = int(sec), int(nanosec)
        m.pose.orientation.w = 1.0
        m.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in shape.points]
        r, g, b, a = shape.colour
        m.color = ColorRGBA(r=r, g=g, b=b, a=a)
        if shape.kind == 'arrow':
            m.scale.x, m.scale.y, m.scale.z = ARROW
        else:
            m.scale.x = WIDTHS.get(shape.name, 0.001)
        out.markers.append(m)
    return out
