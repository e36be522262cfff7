"""The Foxglove layout installed as ``share/tiltrotor_ros/foxglove_layout.json``, made from the
wire contract (topic names, joint and status-field order) so that it cannot drift from it:

    python -m tiltrotor_ros.graph.foxglove > config/foxglove_layout.json

(a test keeps the shipped file equal to this output). Panels: a 3D view of the vehicle's markers
and its ``odom`` pose with its path; plots of the tracking error e(t) (eq. 22; a user script
computes it from ``odom`` and ``reference``), the rotor speeds, the tilts, the normalized det of
the decoupling matrix and the controller's status bits; the ``/clock`` time.
"""

from __future__ import annotations

import json
from typing import Any

from msgs_schema import contract as C

from ..core.controller import STATUS_NAMES

SCRIPT_OUTPUT = "/studio_script/tracking_error"


def _topic(name: str) -> str:
    return C.resolve(name, C.DEFAULT_NAMESPACE)


def error_script() -> str:
    """A Foxglove user script: e(t) of eq. (22) per ``odom``, against the latest ``reference``
    (in a bag, log time = stamp, so the two are in step; live, with the time-only nodes'
    lookahead, the reference can be up to 50 ms ahead)."""
    odom, ref = _topic(C.ODOM), _topic(C.REFERENCE)
    return f"""// e(t) of eq. (22): the horizontal distance between the vehicle and the reference, per odom.
import {{ Input }} from "./types";

export const inputs = ["{odom}", "{ref}"];
export const output = "{SCRIPT_OUTPUT}";

type Time = {{ sec: number; nsec: number }};
type Output = {{ header: {{ stamp: Time; frame_id: string }}; error_m: number; error_x_m: number; error_y_m: number }};

let ref: {{ x: number; y: number }} | undefined;

export default function script(event: Input<"{odom}"> | Input<"{ref}">): Output | undefined {{
  const m = event.message as any;
  if (event.topic === "{ref}") {{
    ref = {{ x: m.points[0].positions[0], y: m.points[0].positions[1] }};
    return undefined;
  }}
  if (ref === undefined) return undefined;
  const ex = m.pose.pose.position.x - ref.x;
  const ey = m.pose.pose.position.y - ref.y;
  const stamp = {{ sec: m.header.stamp.sec, nsec: m.header.stamp.nanosec ?? m.header.stamp.nsec ?? 0 }};
  const header = {{ stamp, frame_id: "{C.WORLD_FRAME}" }};
  return {{ header, error_m: Math.hypot(ex, ey), error_x_m: ex, error_y_m: ey }};
}}
"""


def _plot(title: str, paths: list[tuple[str, str]]) -> dict[str, Any]:
    return {
        "title": title,
        "paths": [
            {"value": v, "enabled": True, "timestampMethod": "headerStamp", "label": label}
            for v, label in paths
        ],
        "showXAxisLabels": True,
        "showYAxisLabels": True,
        "showLegend": True,
        "legendDisplay": "floating",
        "showPlotValuesInLegend": False,
        "isSynced": True,
        "xAxisVal": "timestamp",
        "sidebarDimension": 240,
        "followingViewWidth": 10,
    }


def _joint(topic: str, array: str, joints: tuple[str, ...], name: str) -> str:
    return f"{_topic(topic)}.{array}[{joints.index(name)}]"


def layout() -> dict[str, Any]:
    state_joints = (*C.ROTOR_JOINTS, *C.TILT_JOINTS)
    status = C.STATUS_FIELDS
    bits = ", ".join(
        f"{bit} {name.replace('_', ' ')}" for bit, name in sorted(STATUS_NAMES.items())
    )
    config = {
        "3D!vehicle": {
            "cameraState": {
                "distance": 3.0,
                "perspective": True,
                "phi": 55,
                "thetaOffset": 45,
                "targetOffset": [0, 0, 0],
                "target": [0, 0, 0],
                "targetOrientation": [0, 0, 0, 1],
                "fovy": 45,
                "near": 0.01,
                "far": 5000,
            },
            "followMode": "follow-position",
            "followTf": C.WORLD_FRAME,
            "scene": {"enableStats": False, "backgroundColor": "#15171c"},
            "transforms": {},
            "topics": {
                _topic(C.ODOM): {"visible": True, "type": "arrow", "showHistory": True},
                _topic(C.VEHICLE_MARKERS): {"visible": True},
            },
            "layers": {
                "grid": {
                    "layerId": "foxglove.Grid",
                    "visible": True,
                    "frameId": C.WORLD_FRAME,
                    "size": 20,
                    "divisions": 20,
                    "lineWidth": 1,
                    "color": "#248eff66",
                    "position": [0, 0, 0],
                    "rotation": [0, 0, 0],
                    "order": 1,
                }
            },
            "publish": {"type": "point"},
            "imageMode": {},
        },
        "Plot!error": _plot(
            "tracking error e(t) [m] (eq. 22)",
            [
                (f"{SCRIPT_OUTPUT}.error_m", "e"),
                (f"{SCRIPT_OUTPUT}.error_x_m", "e_x"),
                (f"{SCRIPT_OUTPUT}.error_y_m", "e_y"),
            ],
        ),
        "Plot!rotors": _plot(
            "rotor speeds [rad/s]",
            [
                (_joint(C.ROTOR_STATE, "velocity", state_joints, j), f"omega_{i + 1}")
                for i, j in enumerate(C.ROTOR_JOINTS)
            ],
        ),
        "Plot!tilts": _plot(
            "tilt angles [rad]",
            [
                (_joint(C.ROTOR_STATE, "position", state_joints, j), f"alpha_{i + 1}")
                for i, j in enumerate(C.TILT_JOINTS)
            ],
        ),
        "Plot!det": _plot(
            "normalized det Dbar (singular below 1e-3)",
            [(_joint(C.CONTROLLER_STATUS, "position", status, "det_normalized"), "det_normalized")],
        ),
        "Plot!status": _plot(
            f"controller status bits ({bits})",
            [(_joint(C.CONTROLLER_STATUS, "position", status, "status_bits"), "status_bits")],
        ),
        # Foxglove's diagnostics panel: every node's latest status, worst first (issue: health)
        "DiagnosticSummary!health": {
            "topicToRender": C.DIAGNOSTICS,
            "pinnedIds": [],
            "hardwareIdFilter": "",
            "sortByLevel": True,
        },
        "RawMessages!clock": {
            "topicPath": C.CLOCK,
            "diffEnabled": False,
            "diffMethod": "custom",
            "diffTopicPath": "",
            "showFullMessageForDiff": False,
            "expansion": "all",
        },
    }
    return {
        "configById": config,
        "globalVariables": {},
        "userNodes": {"tracking-error": {"name": "tracking_error", "sourceCode": error_script()}},
        "playbackConfig": {"speed": 1.0},
        "layout": {
            "direction": "row",
            "first": {
                "direction": "column",
                "first": "3D!vehicle",
                "second": {
                    "direction": "row",
                    "first": "DiagnosticSummary!health",
                    "second": "RawMessages!clock",
                    "splitPercentage": 65,
                },
                "splitPercentage": 70,
            },
            "second": {
                "direction": "column",
                "first": {
                    "direction": "column",
                    "first": "Plot!error",
                    "second": "Plot!rotors",
                    "splitPercentage": 50,
                },
                "second": {
                    "direction": "column",
                    "first": "Plot!tilts",
                    "second": {"direction": "row", "first": "Plot!det", "second": "Plot!status"},
                    "splitPercentage": 50,
                },
                "splitPercentage": 50,
            },
            "splitPercentage": 55,
        },
    }


def layout_json() -> str:
    return json.dumps(layout(), indent=2) + "\n"


if __name__ == "__main__":
    print(layout_json(), end="")
