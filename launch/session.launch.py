"""One simulated PI²-AAN training session for a full ROS 2 install: ``ros2 launch launch/session.launch.py``.

The same graph as ``./run_session.sh`` (which the PyPI wheel set runs: it has no ``launch``
package): the options are checked, the session's folders made, the overlay parameter file written
and every node's parameter files checked before any node starts, by
``training_session.session_script`` — the arguments below are its options. Each node reads its own
file of ``config/`` and then the overlay; the session ends when ``session_manager`` exits, which
shuts the launch down. The analysis is a separate step: ``pi2aan-analyze BAG --out BAG.results``.

    ros2 launch launch/session.launch.py profile:=short seed:=1 plant:=sim view:=false
"""

from __future__ import annotations

import os
from pathlib import Path

from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription
from training_session.session_script import prepare, session_nodes

ROOT = Path(__file__).resolve().parents[1]
ARGUMENTS = {"profile": "short", "seed": "1", "plant": "sim", "mode": "lockstep", "out": "", "config": "",
             "rt_priority": "0", "view": "false"}


def _nodes(context, *_args, **_kwargs) -> list:
    """The session's nodes, started after the preflight passed (a bad file raises before any starts)."""
    opt = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    argv = ["--root", str(ROOT), "--profile", opt["profile"], "--seed", opt["seed"], "--plant", opt["plant"],
            "--mode", opt["mode"], "--rt-priority", opt["rt_priority"]]
    argv += ["--out", opt["out"]] if opt["out"] else []
    argv += ["--config", opt["config"]] if opt["config"] else []
    argv += ["--view"] if opt["view"].lower() in ("1", "true") else []
    opts, notes = prepare(argv)
    for note in notes:
        print(f"session.launch.py: {note}")
    actions = []
    for n in session_nodes(opts.plant, opts.view):
        env = {**os.environ, "PI2AAN_RT_PRIORITY": str(opts.rt_priority if n.rt else 0)}
        node = Node(package=n.package, executable=n.executable, name=n.node, output="screen", env=env,
                    parameters=[str(opts.config / n.params_file), str(opts.overlay)])
        actions.append(node)
        if n.node == "session_manager":  # its end is the session's end
            actions.append(RegisterEventHandler(OnProcessExit(target_action=node,
                                                              on_exit=[EmitEvent(event=Shutdown())])))
    print(f"session.launch.py: bag: {opts.out}")
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([*(DeclareLaunchArgument(k, default_value=v) for k, v in ARGUMENTS.items()),
                              OpaqueFunction(function=_nodes)])
