"""A page of your own with viser: the shipped SCT's approach tube, bent with a slider and a button.

The teleop page (``sct-sim teleop``) is one viser layer over the library; this is a smaller
one. It draws the approach constraint of ``assets/sct/pick_cup.json`` in its object frame (the
KMP mean as a line, the generalized cylinder as a translucent mesh, the demonstrations as thin
lines) and bends it with null-space actions (eqs 3, 5, 7): choose ŝ with the slider (the red
sphere), press *Push up 1 cm*; *Undo* drops the last push. The covariance, and so the width of
the tube, never changes; only the mean moves.

    python examples/05_custom_page.py [--port 8081]     # then open http://127.0.0.1:8081
    python examples/05_custom_page.py --small           # build the page, push once, exit
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import viser

from sct_sim.constraints import GeneralizedCylinder
from sct_sim.demos import DemoSet
from sct_sim.learning import NullSpaceAction, spread_actions
from sct_sim.resources import DEFAULT_SCT, SHIPPED_DEMOS
from sct_sim.sct import SharedControlTemplate

parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--host", default="127.0.0.1")
parser.add_argument("--port", type=int, default=8081, help="0 picks a free port")
parser.add_argument("--small", action="store_true", help="build, push once and exit")
args = parser.parse_args()

state = SharedControlTemplate.load(DEFAULT_SCT).state("approach")
kmp, n = state.fitted_kmp, state.n_points
pushes: list[tuple[NullSpaceAction, ...]] = []

server = viser.ViserServer(host=args.host, port=0 if args.small else args.port, verbose=False)
server.scene.set_up_direction("+z")
for i, demo in enumerate(DemoSet.load(SHIPPED_DEMOS).demos):
    seg = demo.segment(0)
    path = (demo.tcp_pos[seg] - demo.object_pose[seg.start, :3]).astype(np.float32)
    server.scene.add_line_segments(f"/demos/{i}", np.stack([path[:-1], path[1:]], axis=1),
                                   (120, 120, 120), thickness=0.002)
s_hat = server.gui.add_slider("s-hat", min=0.0, max=1.0, step=0.01, initial_value=0.3)
push_button = server.gui.add_button("Push up 1 cm")
undo_button = server.gui.add_button("Undo")
status = server.gui.add_markdown("")


def tube() -> GeneralizedCylinder:
    """The approach constraint with every push so far (rebuilt from the reference each time)."""
    actions = tuple(a for p in pushes for a in p)
    return GeneralizedCylinder.from_kmp(kmp, n_points=n, n_std=state.n_std, actions=actions)


def draw() -> None:
    cyl = tube()
    mesh = cyl.to_trimesh(n_around=24)
    centers = cyl.centers.astype(np.float32)
    with server.atomic():
        server.scene.add_mesh_simple("/tube", np.asarray(mesh.vertices, np.float32),
                                     np.asarray(mesh.faces, np.uint32), color=(90, 160, 255),
                                     opacity=0.3)
        server.scene.add_line_segments("/mean", np.stack([centers[:-1], centers[1:]], axis=1),
                                       (0, 90, 220), thickness=0.006)
        i = int(round(s_hat.value * (n - 1)))
        server.scene.add_icosphere("/s_hat", radius=0.008, color=(230, 30, 30),
                                   position=tuple(cyl.centers[i]))
    status.content = (f"{len(pushes)} pushes; directrix {100 * cyl.length:.1f} cm "
                      f"(learned {100 * state.original_length:.1f} cm)")


def push_up(_=None) -> None:
    """One push: 1 cm up at ŝ, spread over nine neighbouring inputs, decorrelated (eq 7)."""
    s = float(s_hat.value)
    unit = spread_actions(s, [0.0, 0.0, 1.0], 9, 0.5, 1 / (n - 1))
    # How far these actions move the mean at ŝ on z: Σ_i P_zz(ŝ, ŝ_i) ξ̂_i,z (the projector is
    # small where the demonstrations agree), so that ξ̂ can be scaled to move it by 1 cm.
    proj = kmp.projector([s], [a.s_hat for a in unit])[0, :, 2, 2]
    effect = float(proj @ [a.xi_hat[2] for a in unit])
    pushes.append(tuple(NullSpaceAction(a.s_hat, a.xi_hat * 0.01 / effect) for a in unit))
    draw()


def undo(_=None) -> None:
    if pushes:
        pushes.pop()
    draw()


s_hat.on_update(lambda _: draw())
push_button.on_click(push_up)
undo_button.on_click(undo)
draw()
print(f"open http://{args.host}:{server.get_port()}")
if args.small:
    i = int(round(s_hat.value * (n - 1)))
    before = tube().centers[i, 2]
    push_up()
    print(f"one push raised the mean at s-hat by {100 * (tube().centers[i, 2] - before):.2f} cm")
    server.stop()
else:
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        server.stop()
