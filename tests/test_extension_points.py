"""The extension points of docs/design.md §2.4 are real seams: a second implementation written
here, outside the package, works where the shipped one does."""

import json
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest

from sct_sim.errors import FileFormatError, InvalidInputError
from sct_sim.resources import shipped_sct
from sct_sim.sct import Runtime, SctState, SharedControlTemplate
from sct_sim.sct.anchors import ANCHORS, ObjectAnchor
from sct_sim.sct.input_mappings import INPUT_MAPPINGS
from sct_sim.sct.transitions import TRANSITIONS
from sct_sim.trials.runner import TrialConfig, TrialRunner
from sct_sim.users import CORRECTORS, PILOTS, CorrectorTask, PilotTask
from sct_sim.users.adapt import adapt


class StraightTube:
    """A minimal :class:`~sct_sim.constraints.Constraint`: a round tube of radius ``radius``
    around the segment a → b, sampled at ``n`` points (one per orientation of the state)."""

    def __init__(self, a, b, radius: float, n: int) -> None:
        self.a, self.b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        self.radius, self.n = float(radius), int(n)
        self.length = float(np.linalg.norm(self.b - self.a))
        self.axis = (self.b - self.a) / self.length
        self.centers = self.a + np.linspace(0.0, 1.0, n)[:, None] * (self.b - self.a)
        self.tangents = np.tile(self.axis, (n, 1))

    def _split(self, p):
        """(along the axis from a, m; the radial offset from the axis)."""
        p = np.asarray(p, dtype=float)
        along = (p - self.a) @ self.axis
        return along, p - self.a - np.multiply.outer(along, self.axis)

    def contains(self, p, tol=1e-9):
        along, radial = self._split(p)
        r = np.linalg.norm(radial, axis=-1)
        inside = (along >= -tol * self.length) & (along <= self.length * (1 + tol))
        inside &= r <= self.radius * (1 + tol)
        return bool(inside) if np.ndim(inside) == 0 else inside

    def project(self, p):
        along, radial = self._split(p)
        along = np.clip(along, 0.0, self.length)
        r = np.linalg.norm(radial, axis=-1, keepdims=True)
        radial = radial * np.minimum(1.0, self.radius / np.maximum(r, 1e-300))
        return self.a + np.multiply.outer(along, self.axis) + radial

    def closest(self, p):
        along, radial = self._split(p)
        s = np.clip(along / self.length, 0.0, 1.0)
        offset = np.asarray(p, dtype=float) - (self.a + np.multiply.outer(s * self.length,
                                                                          self.axis))
        index = np.rint(s * (self.n - 1)).astype(int)
        return (float(s), int(index), offset) if np.ndim(s) == 0 else (s, index, offset)

    def orientation(self, p, quaternions):
        s = self.closest(p)[0]
        q = np.asarray(quaternions, dtype=float)
        x = s * (self.n - 1)
        j = min(int(x), self.n - 2)
        w = x - j
        b = q[j + 1] if q[j] @ q[j + 1] >= 0 else -q[j + 1]
        out = (1 - w) * q[j] + w * b  # normalised linear blend: fine between close rows
        return out / np.linalg.norm(out)

    def transformed(self, rotation, translation):
        r, t = np.asarray(rotation, dtype=float), np.asarray(translation, dtype=float)
        return StraightTube(r @ self.a + t, r @ self.b + t, self.radius, self.n)

    def to_trimesh(self, n_around=32):
        import trimesh

        return trimesh.creation.cylinder(self.radius, segment=[self.a, self.b],
                                         sections=n_around)


def test_the_runtime_drives_through_a_constraint_written_outside_the_package(sim):
    # The paper's object-only SCT: a task-parameterised state rebuilds its own constraint
    # wherever the runtime situates it.
    sct = SharedControlTemplate.load(shipped_sct("pick_cup_object"))
    sim.reset(seed=3)
    approach = sct.states[0]
    assert isinstance(approach, SctState) and approach.anchor == "object" and not approach.frames
    obj = sim.object_pose()[0]
    start = sim.tcp_pose()[0] - obj  # object frame, where the state's anchor puts it
    grasp = approach.constraint.centers[-1]
    tube = StraightTube(start, grasp, radius=0.02, n=approach.n_points)
    assert tube.to_trimesh(16).is_watertight
    approach.constraint = tube

    rt = Runtime(sim, sct)
    world = rt.constraint
    assert isinstance(world, StraightTube) and not rt.entering
    np.testing.assert_allclose(world.a, start + obj, atol=1e-12)
    sideways = np.cross(world.axis, [0.0, 0.0, 1.0])
    sideways /= np.linalg.norm(sideways)
    widest = 0.0
    for k in range(2000):
        if rt.at_end:
            break
        # Along the way, with a hand that drifts sideways: the tube holds the target.
        rt.tick(rt.travel_direction + (0.8 if (k // 50) % 2 else -0.8) * sideways)
        off = rt.target - world.a
        widest = max(widest, float(np.linalg.norm(np.cross(off, world.axis))))
        assert widest <= world.radius * (1 + 1e-9)
        assert -1e-9 <= off @ world.axis <= world.length * (1 + 1e-9)
    assert rt.at_end, f"stopped at s = {rt.progress:.3f}"
    assert widest > 0.99 * world.radius  # the drift pressed the target against the wall
    # The arm followed the target (physics, not a written pose) to the tube's end.
    assert np.linalg.norm(sim.tcp_pose()[0] - world.b) < 0.025
    rt.tick(np.zeros(3), trigger=True)
    assert rt.state.name == "lift" and rt.events[-1][1:] == ("approach", "lift")


class StraightIn:
    """A minimal pilot (:class:`~sct_sim.users.SimulatedUser`): full speed at the grasp point
    with no reaction delay, the trigger once the page says the gripper is there, then up."""

    def __init__(self, task: PilotTask) -> None:
        self.grasp_height = task.grasp_height
        self.reset(0)

    def reset(self, seed) -> None:
        self.trigger_time = None

    def __call__(self, obs):
        if self.trigger_time is not None:
            return np.array([0.0, 0.0, 1.0 if obs.time - self.trigger_time > 0.6 else 0.0]), False
        if obs.at_end:
            self.trigger_time = obs.time
            return np.zeros(3), True
        goal = obs.object_pos + [0.0, 0.0, self.grasp_height]
        return np.clip((goal - obs.tcp_pos) / 0.02, -1.0, 1.0), False


@pytest.fixture
def straight_in():
    PILOTS.register("straight-in", StraightIn)  # a new behaviour: a class and a line
    yield "straight-in"
    PILOTS.unregister("straight-in")


@pytest.mark.slow
def test_a_registered_pilot_runs_trials_by_its_name(straight_in):
    config = TrialConfig(scenario="cup-edge", user=straight_in, time_limit=20.0)
    config.validate()
    runner = TrialRunner(config)
    assert isinstance(runner.pilot, StraightIn)
    record = runner.run(seed=4)
    assert record["success"], record
    assert record["trigger_time_s"] is not None and record["trigger_time_s"] < record["time_s"]
    with pytest.raises(InvalidInputError, match="pilot 'straight-in' cannot drink"):
        TrialConfig(scenario="drink", user=straight_in, sct=None).validate()


def test_unknown_and_repeated_names_are_one_line_errors():
    with pytest.raises(InvalidInputError,
                       match=r"^unknown pilot 'pro'; known: expert, novice, low-bandwidth$"):
        TrialConfig(user="pro").validate()
    with pytest.raises(InvalidInputError, match="^unknown corrector 'pro'; known: expert"):
        CORRECTORS["pro"]
    with pytest.raises(InvalidInputError, match="a pilot named 'novice' is already registered"):
        PILOTS.register("novice", StraightIn)
    assert PILOTS.names()[:3] == ("expert", "novice", "low-bandwidth")


class OnePush:
    """A minimal corrector (:class:`~sct_sim.users.SimulatedCorrector`): one stroke up for a
    second, then satisfied."""

    def __init__(self, task: CorrectorTask) -> None:
        self.done = False
        self.until: float | None = None

    def satisfied(self, runtime) -> bool:
        return self.done

    def command(self, runtime):
        now = runtime.sim.time
        self.until = now + 1.0 if self.until is None else self.until
        self.done = now >= self.until
        return np.zeros(3) if self.done else np.array([0.0, 0.0, 1.0])


@pytest.mark.slow
def test_a_registered_corrector_adapts_by_its_name():
    CORRECTORS.register("one-push", OnePush)
    try:
        sct, report = adapt("thermos", str(shipped_sct("pick_cup_object")), user="one-push",
                            max_time_s=5.0)
    finally:
        CORRECTORS.unregister("one-push")
    assert report["satisfied"] and report["n_strokes"] == 1
    assert 0.9 <= report["modulation_time_s"] <= 1.1 and report["deformation_pct"] != 0.0
    assert len(sct.states[0].corrections) == 1 and "one-push corrector" in sct.source


@dataclass(frozen=True)
class AfterSeconds:
    """A minimal transition condition: fires ``seconds`` after the state was entered."""

    seconds: float
    type: ClassVar[str] = "after_seconds"

    def check(self, world, trigger, since):
        since = world.time if since is None else since
        return world.time - since >= self.seconds - 1e-9, since

    def to_dict(self):
        return {"type": self.type, "seconds": self.seconds}


@dataclass(frozen=True)
class Scaled:
    """A minimal input mapping: the paper's translation at ``gain`` times the speed."""

    gain: float
    type: ClassVar[str] = "scaled"

    def step(self, u, v_max, dt):
        return self.gain * v_max * dt * u

    def to_dict(self):
        return {"type": self.type, "gain": self.gain}


class Raised(ObjectAnchor):
    """A minimal anchor kind, ``"raised:<m>"``: the object's position lifted by so much."""

    def __init__(self, argument: str) -> None:
        self.height = float(argument)

    def origin(self, object_pos, site_pos):
        return object_pos + [0.0, 0.0, self.height]


@pytest.fixture
def registered():
    entries = [(TRANSITIONS, AfterSeconds.type, AfterSeconds),
               (INPUT_MAPPINGS, Scaled.type, Scaled), (ANCHORS, "raised", Raised)]
    for registry, name, cls in entries:  # each a class and a line
        registry.register(name, cls)
    yield
    for registry, name, _ in entries:
        registry.unregister(name)


def test_registered_transition_mapping_and_anchor_load_save_and_run(sim, tmp_path, registered):
    d = json.loads(shipped_sct("pick_cup_object").read_text())
    d["states"][0]["anchor"] = "raised:0.05"
    d["states"][0]["input_mapping"] = {"type": "scaled", "gain": 0.5}
    d["states"][1]["transition"] = {"type": "after_seconds", "seconds": 0.5}
    sct = SharedControlTemplate.from_dict(d)
    again = SharedControlTemplate.load(sct.save(tmp_path / "sct.json"))  # through the file
    assert again.to_dict() == sct.to_dict()
    approach, lift = again.states
    assert approach.input_mapping == Scaled(0.5) and lift.transition == AfterSeconds(0.5)

    sim.reset(seed=1)
    rt = Runtime(sim, again)
    np.testing.assert_allclose(rt.frame_origin, sim.object_pose()[0] + [0, 0, 0.05])
    steps = []
    for _ in range(300):
        before = rt.target.copy()
        rt.tick(rt.travel_direction)
        if not rt.entering:
            steps.append(np.linalg.norm(rt.target - before))
    # Half the paper's speed: 0.5 · v_max · dt per tick where the tube does not cut it short.
    full = again.v_max * sim.control_dt
    assert max(steps) == pytest.approx(0.5 * full, rel=1e-9)
    while not rt.at_end:
        rt.tick(rt.travel_direction)
    rt.tick(np.zeros(3), trigger=True)  # approach → lift
    entered = sim.time
    while not rt.done:
        rt.tick(np.zeros(3))
    assert rt.events[-1][1:] == ("lift", "done")
    assert sim.time - entered == pytest.approx(0.5 + sim.control_dt, abs=1e-6)


@pytest.mark.parametrize(("where", "value", "message"), [
    (("states", 1, "transition"), {"type": "fly"},
     "states[1].transition.type: unknown transition 'fly'; known: user_trigger, lifted"),
    (("states", 0, "input_mapping"), {"type": "warp"},
     "states[0].input_mapping.type: unknown input mapping 'warp'; known: translation"),
    (("input_mapping", "type"), "warp",
     "input_mapping.type: unknown input mapping 'warp'; known: translation"),
    (("states", 0, "anchor"), "moon",
     "state 'approach': unknown anchor 'moon'; known: object, entry, site"),
    (("states", 0, "anchor"), "site:", "a 'site' anchor needs a site name"),
    (("states", 0, "anchor"), "object:cup",
     "the 'object' anchor takes no argument, got 'object:cup'"),
])
def test_unknown_names_in_a_file_are_one_line_errors(tmp_path, where, value, message):
    d = json.loads(shipped_sct("pick_cup_object").read_text())
    *path, key = where
    target = d
    for k in path:
        target = target[k]
    target[key] = value
    (tmp_path / "bad.json").write_text(json.dumps(d))
    with pytest.raises(FileFormatError) as info:
        SharedControlTemplate.load(tmp_path / "bad.json")
    assert message in str(info.value) and "\n" not in str(info.value)
