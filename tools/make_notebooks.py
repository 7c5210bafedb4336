"""Write the notebooks in notebooks/ (outputs stripped). Run: python tools/make_notebooks.py"""

from __future__ import annotations

from pathlib import Path

import nbformat as nbf

ROOT = Path(__file__).resolve().parent.parent / "notebooks"


def nb(cells):
    book = nbf.v4.new_notebook()
    book.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    book.cells = [nbf.v4.new_markdown_cell(c[3:]) if c.startswith("md:") else nbf.v4.new_code_cell(c) for c in cells]
    for i, cell in enumerate(book.cells):
        cell.id = f"cell-{i:02d}"  # stable ids: regenerating changes nothing when the cells did not change
    return book


PAPER = [
    (
        "md:# 1. Reproducing Moreno & Pámanes (2011)\n"
        "\n"
        "The three cases of the paper, their J_op and condition numbers, and the main figures, recomputed "
        "by `pkm`."
    ),
    (
        "import math\n"
        "import tempfile\n"
        "from pathlib import Path\n"
        "\n"
        "import numpy as np\n"
        "from IPython.display import Image, Markdown, display\n"
        "\n"
        "import pkm\n"
        "from pkm.reproduction.cases import cases"
    ),
    (
        "md:## The three cases\n"
        "\n"
        "Case 2 comes out of a minimum-κ_op search over the workspace; case 3 out of a search over the "
        "isotropic designs of eq. (18)."
    ),
    (
        "rows = ['| case | γ1, γ2, γ3 (deg) | ρ (m) | J_op | κ_op | κ_o |', '|---|---|---|---|---|---|']\n"
        "for c in cases():\n"
        "    rows.append(f'| {c.number} | {np.round(c.gamma_deg, 4).tolist()} | {np.round(c.rho, "
        "4).tolist()} | '\n"
        "                f'{np.round(c.J_op, 4).tolist()} | {c.kappa_op:.4f} | {c.kappa_o:.4f} |')\n"
        "display(Markdown('\\n'.join(rows)))"
    ),
    "md:The generic J_op (Pinocchio constraint Jacobians on the URDF + closure sidecar) equals the closed form:",
    (
        "for c in cases():\n"
        "    robot = pkm.load_design(c.design)\n"
        "    J = robot.jacobian(robot.forward(c.rho))\n"
        "    print(c.number, np.abs(J - c.J_op).max())"
    ),
    "md:## Figures\n\n`pkm.reproduction.reproduce.reproduce` writes every figure and `report.json` / `report.md`.",
    (
        "from pkm.reproduction.reproduce import reproduce\n"
        "\n"
        "out = Path(tempfile.mkdtemp())\n"
        "report = reproduce(out, progress=False)\n"
        "print('all printed numbers agree:', report['all_agree'])"
    ),
    (
        "for name in ('fig4a_workspace_Wo.png', 'fig4b_workspace_Wop.png', 'fig6_isotropic_designs.png',\n"
        "             'fig11_abs_error.png', 'kappa_o_map.png', 'kappa_op_map.png'):\n"
        "    display(Image(filename=str(out / name), width=480))"
    ),
    "display(Markdown((out / 'report.md').read_text().split('## Figures')[0]))",
    (
        "md:## Your own design\n\n`reproduce(out, design=...)` studies another design: the report names it and its "
        "parameters, keeps the paper's checks that still apply (those on the paper's own cases), reports the paper's "
        "relations evaluated on this design as findings, and says which of the paper's checks do not apply."
    ),
    (
        "mine = reproduce(out / 'gamma1_50', design=pkm.Design.from_degrees(50, 45), progress=False)\n"
        "print(mine['design']['name'], '| paper checks that apply:', len(mine['paper_checks']),\n"
        "      '| all agree:', mine['all_agree'])\nfor c in mine['paper_checks_not_applicable']:\n"
        "    print('does not apply:', c['quantity'])\n"
        "display(Image(filename=str(out / 'gamma1_50' / 'kappa_op_map.png'), width=480))"
    ),
]

POSES = [
    (
        "md:# 2. Poses in MeshCat\n"
        "\n"
        "The viewer serves a MeshCat scene on the loopback interface; `render_static()` embeds a "
        "self-contained copy in the notebook."
    ),
    "import numpy as np\nfrom IPython.display import display\n\nimport pkm\nimport viz",
    (
        "md:## The three cases\n"
        "\n"
        "The blue curve is the velocity ellipse of J_op at the tool (a circle where κ_op = 1); the tool "
        "marker is green when J_op is well conditioned, red near a singularity."
    ),
    (
        "server = viz.MeshcatServer()\n"
        "for n in (1, 2, 3):\n"
        "    v = viz.case_viewer(n, server=server)\n"
        "    print(f'case {n}: kappa_op = {v.kappa:.4f}')\n"
        "    display(v.vis.render_static())\n"
        "    v.close()"
    ),
    (
        "md:## An animation\n\nThe table travels while the sliders "
        "move. `Viewer.animate` closes the loop at every frame "
        "(each solve seeded with the previous one); the configurations are then recorded as a MeshCat animation "
        "(`meshcat.animation.Animation`, one keyframe per "
        "configuration: Pinocchio's `MeshcatVisualizer.display` writes "
        "the placements into the frame), so the exported page plays it. The magenta trace is the tool's path on the "
        "workpiece: it rides on the table. Use the *Animations* panel of *Open Controls* to replay or scrub."
    ),
    (
        "from meshcat.animation import Animation\nimport pinocchio as pin\n\n"
        "v = viz.Viewer(pkm.load('assisted_pkm'))  # its own server: the animation stays in this scene only\n"
        "seq = np.linspace([0.8, 0.8, -0.6], [1.0, 0.7, 0.6], 40)  # rho1, rho2, rho3 (m), 40 frames\n"
        "qs = v.animate(seq, sleep=False)\nprint(len(qs), 'frames, last kappa_op', round(v.kappa, 4))\n"
        "for node in ('tool', 'ellipse', 'closure'):  # overlays drawn for one pose only\n"
        "    v.vis['overlays'][node].delete()\n"
        "\n"
        "model = v.robot.model\ndata = model.createData()\ntable = model.getFrameId('table')\n"
        "anim = Animation(default_framerate=20)  # frames per second\nlive = v.pviz.viewer\ntry:\n"
        "    for f, q in enumerate(qs):\n        with anim.at_frame(v.vis, f) as frame:\n"
        "            v.pviz.viewer = frame  # record the body placements of q as keyframe f\n"
        "            v.pviz.display(q)\n            pin.framesForwardKinematics(model, data, q)\n"
        "            frame['overlays/trace'].set_transform(data.oMf[table].homogeneous) "
        " # the trace rides on the table\n"
        "finally:\n"
        "    v.pviz.viewer = live\n"
        "v.vis.set_animation(anim, play=True, repetitions=1)  # plays once; replay it from Open Controls > "
        "Animations\n"
        "display(v.vis.render_static())\nv.close()"
    ),
    "md:## A tool path through the redundancy resolution (eq. 7)",
    (
        "v = viz.Viewer(pkm.load('assisted_pkm'), server=server)\n"
        "start = v.display([0.8, 0.8, 0.0])\n"
        "v.clear_trace()\n"
        "p0 = v.robot.frame_position(start, 'tool', 'table')[:2]\n"
        "path = [p0 + 0.15 * np.array([np.cos(a) - 1, np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 24)]\n"
        "qs = v.follow_path(path, [0.8, 0.8, 0.0])\n"
        "print('end error (m):', np.linalg.norm(v.robot.frame_position(qs[-1], 'tool', 'table')[:2] - "
        "path[-1]))\n"
        "display(v.vis.render_static())"
    ),
    (
        "md:## Bad input\n"
        "\n"
        "Actuated values that cannot close raise a `pkm.errors` exception; the viewer keeps its last pose "
        "and stays usable."
    ),
    (
        "try:\n"
        "    v.display([1.5, 1.5, 0.0])\n"
        "except pkm.PkmError as exc:\n"
        "    print(type(exc).__name__ + ':', exc)\n"
        "v.display([0.9, 0.9, 0.0])\n"
        "print('still usable, kappa_op =', round(v.kappa, 4))"
    ),
    "v.close()\nserver.close()\nprint('server stopped:', not server.running)",
]

OWN = [
    (
        "md:# 3. Your own closed-loop robot\n\nA planar five-bar described here with the project's description API "
        "(`pkm.describe.description`: `Link`, `Joint`, `Shape`, "
        "`Description`), written as a URDF plus a closure sidecar, "
        "loaded with `pkm.load`, its Jacobian and κ map, shown in MeshCat."
    ),
    (
        "import tempfile\n"
        "from pathlib import Path\n"
        "\n"
        "import matplotlib.pyplot as plt\n"
        "import numpy as np\n"
        "from IPython.display import display\n"
        "\n"
        "import pkm\nimport viz\nfrom pkm.describe.description import Description, Joint, Link, Shape\n"
        "from pkm.describe.urdf_gen import description_sidecar_text, description_urdf_text"
    ),
    (
        "md:## The description\n"
        "\n"
        "Two proximal bars on motors `m1`, `m2` at x = ∓d/2, two distal bars on elbows `e1`, `e2`, "
        "and a tip frame at the end of each distal bar; the closure "
        "sidecar welds `tip1` to `tip2` (a '3d' closure: the "
        "points coincide). Lengths in m, masses in kg, inertias in kg m² (solid aluminium boxes); materials are the "
        "project's (`pkm.describe.description.MATERIALS`)."
    ),
    (
        "d, l1, l2 = 0.4, 0.5, 0.7  # base distance, proximal and distal lengths (m)\n\n"
        "def bar(name, length, material, z, width=0.03, height=0.02):\n"
        '    """A box-shaped bar along its frame\'s x axis, from 0 to length (m)."""\n'
        "    m = 2700.0 * length * width * height\n"
        "    inertia = (m * (width**2 + height**2) / 12, m * (length**2 + height**2) / 12, m * (length**2 "
        "+ width**2) / 12)\n"
        "    return Link(name, (Shape('box', (length / 2, 0, z), (0, 0, 0), (length, width, height), material),),\n"
        "                com=(length / 2, 0, 0), mass=m, inertia=inertia)\n\n"
        "limits = (-np.pi, np.pi, 1.0, 1.0)  # lower, upper (rad), effort (N m), velocity (rad/s)\n"
        "elements = [Link('base', (Shape('box', (0, 0, -0.03), (0, 0, 0), (d + 0.1, 0.06, 0.02), 'rail'),),\n"
        "                 com=(0, 0, -0.03), mass=1.0, inertia=(1e-3, 1e-2, 1e-2))]\n"
        "for i, x in ((1, -d / 2), (2, d / 2)):\n    elements += [\n"
        "        Joint(f'm{i}', 'revolute', 'base', f'prox{i}', xyz=(x, 0, 0), axis=(0, 0, 1), limits=limits),\n"
        "        bar(f'prox{i}', l1, 'link_ac', 0.02),\n"
        "        Joint(f'e{i}', 'revolute', f'prox{i}', f'dist{i}', xyz=(l1, 0, 0), axis=(0, 0, 1), limits=limits),\n"
        "        bar(f'dist{i}', l2, 'link_bc', 0.05 * i),\n"
        "        Joint(f'fix{i}', 'fixed', f'dist{i}', f'tip{i}', xyz=(l2, 0, 0)),\n"
        "        Link(f'tip{i}', (Shape('cylinder', (0, 0, 0.02), (0, 0, 0), (0.012, 0.1), 'tool'),), mass=0.01,\n"
        "             inertia=(1e-6, 1e-6, 1e-6)),\n    ]\n"
        "desc = Description('my_fivebar', None, tuple(elements), closure=('tip1', 'tip2'), closure_type='3d',\n"
        "                   actuated=('m1', 'm2'))\n"
        "print(len(desc.links), 'links,', len(desc.joints), 'joints')"
    ),
    (
        "folder = Path(tempfile.mkdtemp())\n(folder / 'my_fivebar.urdf').write_text(description_urdf_text(desc))\n"
        "(folder / 'my_fivebar.closures.yaml').write_text(description_sidecar_text(desc))\n"
        "print((folder / 'my_fivebar.closures.yaml').read_text())\nrobot = pkm.load(folder / 'my_fivebar.urdf')\nrobot"
    ),
    (
        "md:## Forward kinematics and the Jacobian\n"
        "\n"
        "The seed picks the assembly mode (here the elbows out, tool above the base)."
    ),
    (
        "seed = np.array([2.0, -1.2, 1.1, 1.2])\n"
        "q = robot.forward([2.0, 1.1], seed=seed)\n"
        "J = robot.jacobian(q, frame='tip1', reference='world')\n"
        "print('tool at', robot.frame_position(q, 'tip1')[:2].round(4), 'm')\n"
        "print('J (m/rad) =\\n', J.round(4), '\\nkappa =', round(pkm.kappa(J), 4))"
    ),
    "md:Check against central finite differences of the closed-loop forward kinematics:",
    (
        "h = 1e-6\n"
        "cols = []\n"
        "for k in range(2):\n"
        "    e = np.zeros(2); e[k] = h\n"
        "    pp = robot.frame_position(robot.forward(np.array([2.0, 1.1]) + e, seed=q), 'tip1')[:2]\n"
        "    pm = robot.frame_position(robot.forward(np.array([2.0, 1.1]) - e, seed=q), 'tip1')[:2]\n"
        "    cols.append((pp - pm) / (2 * h))\n"
        "print('max |J - FD| =', np.abs(J - np.column_stack(cols)).max())"
    ),
    (
        "md:## κ over the actuator space\n"
        "\n"
        "The batch path (`pkm.paper.batch.generic_jacobians`) evaluates J at every closed configuration of "
        "a grid."
    ),
    (
        "from pkm.paper.batch import generic_jacobians\n"
        "\n"
        "m1 = np.linspace(1.2, 2.8, 60)\n"
        "m2 = np.linspace(0.3, 1.9, 60)\n"
        "K = np.full((m2.size, m1.size), np.nan)\n"
        "for i, b in enumerate(m2):\n"
        "    prev = q\n"
        "    for j, a in enumerate(m1):\n"
        "        try:\n"
        "            qq = robot.forward([a, b], seed=prev)\n"
        "            K[i, j] = pkm.kappa(generic_jacobians(robot, qq[None], frame='tip1', "
        "reference='world')[0])\n"
        "            prev = qq\n"
        "        except pkm.PkmError:\n"
        "            pass\n"
        "plt.figure(figsize=(5, 4))\n"
        "plt.pcolormesh(m1, m2, np.log10(K), shading='auto')\n"
        "plt.colorbar(label='log10 κ')\n"
        "plt.xlabel('m1 (rad)'); plt.ylabel('m2 (rad)'); plt.title('κ of the five-bar')\n"
        "plt.show()"
    ),
    "md:## In MeshCat",
    (
        "with viz.Viewer(robot, frame='tip1') as v:\n"
        "    v.display_q(q)\n"
        "    v.show_frames('tip1')\n"
        "    print('closed:', v.closed, ' kappa:', round(v.kappa, 4))\n"
        "    display(v.vis.render_static())"
    ),
]

FIVEBAR_XACRO = (
    '<?xml version="1.0"?>\n'
    '<robot name="fivebar" xmlns:xacro="http://www.ros.org/wiki/xacro">\n'
    '  <xacro:arg name="d" default="0.5"/>\n'
    '  <xacro:arg name="l1" default="0.6"/>\n'
    '  <xacro:arg name="l2" default="0.8"/>\n'
    '  <xacro:property name="d" value="$(arg d)"/>\n'
    '  <xacro:property name="l1" value="$(arg l1)"/>\n'
    '  <xacro:property name="l2" value="$(arg l2)"/>\n'
    '  <link name="base"/>\n'
    '  <xacro:macro name="leg" params="i x tip">\n'
    '    <link name="prox_${i}"/><link name="dist_${i}"/><link name="${tip}"/>\n'
    '    <joint name="q${i}" type="revolute"><parent link="base"/><child link="prox_${i}"/>\n'
    '      <origin xyz="${x} 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1" '
    'velocity="1"/></joint>\n'
    '    <joint name="p${i}" type="revolute"><parent link="prox_${i}"/><child link="dist_${i}"/>\n'
    '      <origin xyz="${l1} 0 0"/><axis xyz="0 0 1"/><limit lower="-3.14159" upper="3.14159" effort="1" '
    'velocity="1"/></joint>\n'
    '    <joint name="fix_${i}" type="fixed"><parent link="dist_${i}"/><child link="${tip}"/>\n'
    '      <origin xyz="${l2} 0 0"/></joint>\n'
    "  </xacro:macro>\n"
    '  <xacro:leg i="1" x="${-d/2}" tip="tool"/>\n'
    '  <xacro:leg i="2" x="${d/2}" tip="tip_2"/>\n'
    "</robot>\n"
)

DESIGN = [
    (
        "md:# 4. Designing a five-bar\n\n"
        "Dimensional synthesis with `pkm.synthesis`: a parametric five-bar (a xacro file whose `<xacro:arg>`s are "
        "its link lengths), a task region it must reach in one assembly and working mode, and the proximal and "
        "distal lengths that make its Jacobian best conditioned there (the smallest κ_max over the region)."
    ),
    (
        "import tempfile\n"
        "from pathlib import Path\n"
        "\n"
        "import numpy as np\n"
        "from IPython.display import Image, Markdown, display\n"
        "\n"
        "import pkm\n"
        "from pkm.synthesis import synthesize\n"
        "from pkm.synthesis.parametric import XacroRobot\n"
        "from pkm.synthesis.region import parse_region"
    ),
    (
        "md:## The parametric robot\n\n"
        "Motors `q1`, `q2` at x = ∓d/2, proximal links `l1`, distal links `l2` (m). The closure sidecar beside "
        "`fivebar.urdf.xacro` is `fivebar.closures.yaml`; its `home` (motor angles, rad) picks the mode: both "
        "elbows out, the tool above the base."
    ),
    (
        f"xacro_text = {FIVEBAR_XACRO!r}\n"
        "folder = Path(tempfile.mkdtemp())\n"
        "(folder / 'fivebar.urdf.xacro').write_text(xacro_text)\n"
        "(folder / 'fivebar.closures.yaml').write_text(\n"
        "    'closed_loop: [[tool, tip_2]]\\ntype: [3d]\\nname_mot: [q1, q2]\\neffector: tool\\nhome: [2.0, 1.1]\\n')\n"
        "builder = XacroRobot.from_file(folder / 'fivebar.urdf.xacro')\n"
        "print('design parameters and defaults (m):', builder.defaults(), '| sidecar:', builder.closures.name)\n"
        "robot = builder.build({'l1': 0.6, 'l2': 0.8})\n"
        "print(robot, 'home tool position (m):', robot.frame_position(robot.home, 'tool')[:2].round(4))"
    ),
    (
        "md:## The synthesis\n\n"
        "The region is a disk of radius 0.15 m centred 0.9 m above the base, checked every 0.075 m (rim "
        "included) and its worst point refined. One objective: differential evolution then a polish, seeded. "
        "`workers=0` evaluates here; `workers=2` (the default: the CPU count) runs a Dask LocalCluster on "
        "127.0.0.1, with the same result."
    ),
    (
        "out = folder / 'synthesis'\n"
        "region = parse_region(['disk', '0', '0.9', '0.15'], 0.075)\n"
        "result = synthesize(folder / 'fivebar.urdf.xacro', [('l1', 0.4, 0.8), ('l2', 0.6, 1.2)],\n"
        "                    objectives=['kappa_max'], region=region, budget=16, workers=0, out=out)\n"
        "print(result['counts'])\n"
        "print('best:', result['best']['params'], result['best']['objectives'])"
    ),
    "display(Image(filename=str(out / 'convergence.png'), width=480))",
    "display(Markdown((out / 'report.md').read_text()))",
    (
        "md:## The best design, loaded back\n\n"
        "`best.urdf` and `best.closures.yaml` load like any robot; κ over the region from its own inverse "
        "kinematics:"
    ),
    (
        "best = pkm.load(out / 'best.urdf')\n"
        "q = best.home\n"
        "kappas = []\n"
        "for p in region.points:\n"
        "    q = best.inverse(p, frame='tool', reference='world', rows='xy', seed=q)\n"
        "    kappas.append(pkm.kappa(best.jacobian(q, frame='tool', reference='world')))\n"
        "print(f'{len(kappas)} region points reached, kappa from {min(kappas):.4f} to {max(kappas):.4f}')\n"
        "display(Image(filename=str(out / 'kappa_map.png'), width=480))"
    ),
]


def main():
    ROOT.mkdir(exist_ok=True)
    for fname, cells in (
        ("01_reproduce_the_paper.ipynb", PAPER),
        ("02_poses_in_meshcat.ipynb", POSES),
        ("03_your_own_closed_loop_robot.ipynb", OWN),
        ("04_designing_a_fivebar.ipynb", DESIGN),
    ):
        nbf.write(nb(cells), ROOT / fname)
        print(ROOT / fname)


if __name__ == "__main__":
    main()
