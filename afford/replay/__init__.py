"""``afford replay``: turn a run folder (or a bare experience log) into a Rerun recording.

The recording is written to ``RUN/replay.rrd`` by default (atomically: a temporary name, then a
rename), so it works on a headless machine; ``--connect URL`` also streams it to a running viewer
and ``--spawn`` opens the written file in a new native viewer. Unreachable viewers are reported
in one line and never block the file. ``--episodes 0-4,7`` replays only those episodes.

Replay knows no particular world: the run's world kind (from the log's metadata) comes from the
registry (:func:`afford.worlds.get_kind`) with its config model and its
:class:`~afford.worlds.drawing.Drawing`, which says how the arena, the robot and each object look.

Modules, in the order a replay runs through them:

- :mod:`~afford.replay.inputs`: read the run (log, world, state space, learning curve);
- :mod:`~afford.replay.scene`: the objects lying in the world over an episode, from the
  episode-start layout and the logged pick/drop events (old logs without events: inferred from
  the snapshots, a dropped object drawn at the robot's gripper point);
- :mod:`~afford.replay.series`: the scalar series (rewards, returns, learning curve, states);
- :mod:`~afford.replay.graph`: the internal-state graph over time (pure);
- :mod:`~afford.replay.timeline`: everything the recording shows, as plain data (pure);
- :mod:`~afford.replay.provenance`: the experiences behind each state and split (docs/explain.md);
- :mod:`~afford.replay.senders`: send a timeline to a Rerun recording stream, and the blueprint;
- :mod:`~afford.replay.viewer`: ``--connect`` and ``--spawn``;
- :mod:`~afford.replay.rrdpipe`: the ``.rrd`` file, written through a pipe (a full disk is an
  error of this process, naming the output);
- :mod:`~afford.replay.recording`: :func:`run_replay`, tying them together.

Entity layout (every path is listed in :data:`ENTITY_PATHS` and :data:`GRAPH_PATHS`)::

    world                      y-up mirror transform (Rerun's 2D views are y-down)
    world/arena                arena walls (static)
    world/objects              outlines of the objects lying in the arena, in their colour
    world/trajectory           robot path of the current action, coloured by action
    world/robot                robot pose (translation + rotation about z) at the control rate
    world/robot/body           robot circle and heading line (static, robot frame)
    world/robot/camera         camera view cone, fov and range from the run's config (static)
    world/robot/held           the held object, drawn in front of the robot
    graph/states               internal-state graph (train-policy runs): state nodes, small
                               transition nodes labelled ``action p=...``, directed edges
    metrics/rewards/{reward,episode_return}
    metrics/learning/{eval_return,eval_ci_low,eval_ci_high}     (learning_curve.csv)
    metrics/states/{states_visited,splits}
    provenance/states/<label>  per internal state: a row at every experience that started in
                               it (position, skill, outcome, the rule of every condition that
                               fired); static: a text document and AnyValues ``experiences``
    provenance/splits/<i>      per split: a row at every experience of its evidence (side of
                               the split's rule, rules fired), a WARN row where it was made
                               (:mod:`~afford.replay.provenance`; train-policy runs)
    log/experiences            one text line per experience
    log/episodes               one text line per episode start / end

Timelines
    ``experience``  global index of the experience in the log; at index ``i`` the world shows
                    the situation *after* experience ``i`` (end pose, objects, held object).
    ``sim_time``    simulated seconds, episodes laid end to end (each episode's clock starts at
                    0 in the log; here episode k starts where episode k-1 ended), so scrubbing
                    shows the robot moving at the control rate.
"""

from __future__ import annotations

from afford.replay.graph import Folding, GraphTimeline, build_graph
from afford.replay.inputs import (
    ReplayWorld,
    RunInputs,
    default_out,
    load_run,
    parse_episodes,
    resolve_world,
)
from afford.replay.recording import ReplaySummary, run_replay
from afford.replay.scene import Scene
from afford.replay.timeline import Timeline, build_timeline
from afford.replay.viewer import normalize_url

ENTITY_PATHS: tuple[str, ...] = (
    "world", "world/arena", "world/objects", "world/trajectory", "world/robot", "world/robot/body",
    "world/robot/camera", "world/robot/held", "metrics/rewards/reward",
    "metrics/rewards/episode_return", "log/experiences", "log/episodes",
)
GRAPH_PATHS: tuple[str, ...] = ("graph/states",)

__all__ = ["ENTITY_PATHS", "GRAPH_PATHS", "Folding", "GraphTimeline", "ReplaySummary",
           "ReplayWorld", "RunInputs", "Scene", "Timeline", "build_graph", "build_timeline",
           "default_out", "load_run", "normalize_url", "parse_episodes", "resolve_world",
           "run_replay"]
