"""Write the notebooks in notebooks/ (outputs stripped). Run: python tools/make_notebooks.py"""

from __future__ import annotations

from pathlib import Path

import nbformat as nbf

ROOT = Path(__file__).resolve().parent.parent / "notebooks"


def nb(cells):
    book = nbf.v4.new_notebook()
    book.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    book.cells = [nbf.v4.new_markdown_cell(c[3:]) if c.startswith("md:") else nbf.v4.new_code_cell(c) for c in cells]
    return book


PAPER = [
    "md:# 1. Reproducing Moreno & Pámanes (2011)\n\nThe three cases of the paper, their J_op and condition numbers, and the main figures, recomputed by `pkm`.",
    "import math\nimport tempfile\nfrom pathlib import Path\n\nimport numpy as np\nfrom IPython.display import Image, Markdown, display\n\nimport pkm\nfrom pkm.reproduction.cases import cases",
    "md:## The three cases\n\nCase 2 comes out of a minimum-κ_op search over the workspace; case 3 out of a search over the isotropic designs of eq. (18).",
    "rows = ['| case | γ1, γ2, γ3 (deg) | ρ (m) | J_op | κ_op | κ_o |', '|---|---|---|---|---|---|']\nfor c in cases():\n    rows.append(f'| {c.number} | {np.round(c.gamma_deg, 4).tolist()} | {np.round(c.rho, 4).tolist()} | '\n                f'{np.round(c.J_op, 4).tolist()} | {c.kappa_op:.4f} | {c.kappa_o:.4f} |')\ndisplay(Markdown('\\n'.join(rows)))",
    "md:The generic J_op (Pinocchio constraint Jacobians on the URDF + closure sidecar) equals the closed form:",
    "for c in cases():\n    robot = pkm.load_design(c.design)\n    J = robot.jacobian(robot.forward(c.rho))\n    print(c.number, np.abs(J - c.J_op).max())",
    "md:## Figures\n\n`pkm.reproduction.reproduce.reproduce` writes every figure and `report.json` / `report.md`.",
    "from pkm.reproduction.reproduce import reproduce\n\nout = Path(tempfile.mkdtemp())\nreport = reproduce(out, progress=False)\nprint('all printed numbers agree:', report['all_agree'])",
    "for name in ('fig4a_workspace_Wo.png', 'fig4b_workspace_Wop.png', 'fig6_isotropic_designs.png',\n             'fig11_abs_error.png', 'kappa_o_map.png', 'kappa_op_map.png'):\n    display(Image(filename=str(out / name), width=480))",
    "display(Markdown((out / 'report.md').read_text()))",
]

POSES = [
    "md:# 2. Poses in MeshCat\n\nThe viewer serves a MeshCat scene on the loopback interface; `render_static()` embeds a self-contained copy in the notebook.",
    "import numpy as np\nfrom IPython.display import display\n\nimport pkm\nimport viz",
    "md:## The three cases\n\nThe blue curve is the velocity ellipse of J_op at the tool (a circle where κ_op = 1); the tool marker is green when J_op is well conditioned, red near a singularity.",
    "server = viz.MeshcatServer()\nfor n in (1, 2, 3):\n    v = viz.case_viewer(n, server=server)\n    print(f'case {n}: kappa_op = {v.kappa:.4f}')\n    display(v.vis.render_static())\n    v.close()",
    "md:## An animation\n\nThe table travels while the sliders move; the magenta trace is the tool's path on the workpiece.",
    "v = viz.Viewer(pkm.load('assisted_pkm'), server=server)\nseq = np.linspace([0.8, 0.8, -0.6], [1.0, 0.7, 0.6], 25)\nqs = v.animate(seq, sleep=False)\nprint(len(qs), 'frames, last kappa_op', round(v.kappa, 4))\ndisplay(v.vis.render_static())",
    "md:## A tool path through the redundancy resolution (eq. 7)",
    "start = v.display([0.8, 0.8, 0.0])\nv.clear_trace()\np0 = v.robot.frame_position(start, 'tool', 'table')[:2]\npath = [p0 + 0.15 * np.array([np.cos(a) - 1, np.sin(a)]) for a in np.linspace(0, 2 * np.pi, 24)]\nqs = v.follow_path(path, [0.8, 0.8, 0.0])\nprint('end error (m):', np.linalg.norm(v.robot.frame_position(qs[-1], 'tool', 'table')[:2] - path[-1]))\ndisplay(v.vis.render_static())",
    "md:## Bad input\n\nActuated values that cannot close raise a `pkm.errors` exception; the viewer keeps its last pose and stays usable.",
    "try:\n    v.display([1.5, 1.5, 0.0])\nexcept pkm.PkmError as exc:\n    print(type(exc).__name__ + ':', exc)\nv.display([0.9, 0.9, 0.0])\nprint('still usable, kappa_op =', round(v.kappa, 4))",
    "v.close()\nserver.close()\nprint('server stopped:', not server.running)",
]

OWN = [
    "md:# 3. Your own closed-loop robot\n\nA planar five-bar written here as a URDF plus a closure sidecar, loaded with `pkm.load`, its Jacobian and κ map, shown in MeshCat.",
    "import tempfile\nfrom pathlib import Path\n\nimport matplotlib.pyplot as plt\nimport numpy as np\nfrom IPython.display import display\n\nimport pkm\nimport viz",
    "URDF = '''<?xml version=\"1.0\"?>\n<robot name=\"my_fivebar\">\n  <material name=\"a\"><color rgba=\"0.95 0.55 0.1 1\"/></material>\n  <material name=\"b\"><color rgba=\"0.2 0.7 0.3 1\"/></material>\n  <link name=\"base\"/>\n{links}\n</robot>\n'''\n\ndef bar(name, length, mat, z):\n    return (f'  <link name=\"{name}\"><inertial><origin xyz=\"{length/2} 0 0\"/><mass value=\"1\"/>'\n            f'<inertia ixx=\"1e-3\" ixy=\"0\" ixz=\"0\" iyy=\"1e-2\" iyz=\"0\" izz=\"1e-2\"/></inertial>'\n            f'<visual><origin xyz=\"{length/2} 0 {z}\"/><geometry><box size=\"{length} 0.03 0.02\"/></geometry>'\n            f'<material name=\"{mat}\"/></visual></link>')\n\ndef joint(name, parent, child, x, kind='revolute'):\n    lim = '<limit lower=\"-3.14159\" upper=\"3.14159\" effort=\"1\" velocity=\"1\"/>' if kind == 'revolute' else ''\n    return (f'  <joint name=\"{name}\" type=\"{kind}\"><parent link=\"{parent}\"/><child link=\"{child}\"/>'\n            f'<origin xyz=\"{x} 0 0\"/><axis xyz=\"0 0 1\"/>{lim}</joint>')\n\nd, l1, l2 = 0.4, 0.5, 0.7\nparts = []\nfor i, x in ((1, -d / 2), (2, d / 2)):\n    parts += [bar(f'prox{i}', l1, 'a', 0.02), joint(f'm{i}', 'base', f'prox{i}', x),\n              bar(f'dist{i}', l2, 'b', 0.05 * i), joint(f'e{i}', f'prox{i}', f'dist{i}', l1),\n              f'  <link name=\"tip{i}\"/>', joint(f'fix{i}', f'dist{i}', f'tip{i}', l2, 'fixed')]\nfolder = Path(tempfile.mkdtemp())\n(folder / 'my_fivebar.urdf').write_text(URDF.format(links='\\n'.join(parts)))\n(folder / 'my_fivebar.closures.yaml').write_text(\n    \"closed_loop: [[tip1, tip2]]\\ntype: ['3d']\\nname_mot: [m1, m2]\\n\")\nrobot = pkm.load(folder / 'my_fivebar.urdf')\nrobot",
    "md:## Forward kinematics and the Jacobian\n\nThe seed picks the assembly mode (here the elbows out, tool above the base).",
    "seed = np.array([2.0, -1.2, 1.1, 1.2])\nq = robot.forward([2.0, 1.1], seed=seed)\nJ = robot.jacobian(q, frame='tip1', reference='world')\nprint('tool at', robot.frame_position(q, 'tip1')[:2].round(4), 'm')\nprint('J (m/rad) =\\n', J.round(4), '\\nkappa =', round(pkm.kappa(J), 4))",
    "md:Check against central finite differences of the closed-loop forward kinematics:",
    "h = 1e-6\ncols = []\nfor k in range(2):\n    e = np.zeros(2); e[k] = h\n    pp = robot.frame_position(robot.forward(np.array([2.0, 1.1]) + e, seed=q), 'tip1')[:2]\n    pm = robot.frame_position(robot.forward(np.array([2.0, 1.1]) - e, seed=q), 'tip1')[:2]\n    cols.append((pp - pm) / (2 * h))\nprint('max |J - FD| =', np.abs(J - np.column_stack(cols)).max())",
    "md:## κ over the actuator space\n\nThe batch path (`pkm.paper.batch.generic_jacobians`) evaluates J at every closed configuration of a grid.",
    "from pkm.paper.batch import generic_jacobians\n\nm1 = np.linspace(1.2, 2.8, 60)\nm2 = np.linspace(0.3, 1.9, 60)\nK = np.full((m2.size, m1.size), np.nan)\nfor i, b in enumerate(m2):\n    prev = q\n    for j, a in enumerate(m1):\n        try:\n            qq = robot.forward([a, b], seed=prev)\n            K[i, j] = pkm.kappa(generic_jacobians(robot, qq[None], frame='tip1', reference='world')[0])\n            prev = qq\n        except pkm.PkmError:\n            pass\nplt.figure(figsize=(5, 4))\nplt.pcolormesh(m1, m2, np.log10(K), shading='auto')\nplt.colorbar(label='log10 κ')\nplt.xlabel('m1 (rad)'); plt.ylabel('m2 (rad)'); plt.title('κ of the five-bar')\nplt.show()",
    "md:## In MeshCat",
    "with viz.Viewer(robot, frame='tip1') as v:\n    v.display_q(q)\n    v.show_frames('tip1')\n    print('closed:', v.closed, ' kappa:', round(v.kappa, 4))\n    display(v.vis.render_static())",
]


def main():
    ROOT.mkdir(exist_ok=True)
    for fname, cells in (("01_reproduce_the_paper.ipynb", PAPER), ("02_poses_in_meshcat.ipynb", POSES),
                         ("03_your_own_closed_loop_robot.ipynb", OWN)):
        nbf.write(nb(cells), ROOT / fname)
        print(ROOT / fname)


if __name__ == "__main__":
    main()
