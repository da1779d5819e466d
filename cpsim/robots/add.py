"""``cpsim robot add``: a robot folder from a URDF (or an MJCF), with a draft robot.toml.

What it does, in order (any failure: one line, exit 2, nothing left in ``--out``):

1. reads the model and resolves every mesh (``package://`` against the installed
   example-robot-data and the folders around the file);
2. fixes the base: the root link, or ``--base``, which must be the root or the child of a
   joint from the root (a floating or fixed joint to a ``world`` link is dropped);
3. maps roles from the joint and link names (side: left/right, l_/r_; arm: shoulder, elbow,
   wrist, arm; leg: hip, knee, ankle, leg; trunk: waist, torso, chest; neck: neck, head;
   eyes: eye), or takes them from ``--roles FILE`` (a TOML of robot.toml's tables);
4. adds a site at each shoulder and hand, a torque motor on every hinge (the URDF's effort
   limits; a joint without one gets a draft limit, marked in robot.toml);
5. checks MuJoCo against Pinocchio and the 25 grid targets, and prints a one-screen summary.

The folder holds robot.urdf (the source with absolute mesh paths and the base fixed; the meshes
stay where they are installed), scene.xml, robot.toml and README.md.
"""

from __future__ import annotations

import math
import re
import shutil
import tempfile
import tomllib
from pathlib import Path
from typing import Any
from xml.etree import ElementTree

from cpsim.errors import ModelError
from cpsim.robots import model_files

#: Effort limit [N m] written for a hinge whose URDF gives none (marked as a draft).
DRAFT_TORQUE_NM = 100.0
#: Feet (the lowest point) this far above the floor [m] when the base is placed.
FLOOR_CLEARANCE_M = 0.05

_SIDE = {"right": re.compile(r"(^|[_\W\d])(right|r)([_\W\d]|$)|right", re.I),
         "left": re.compile(r"(^|[_\W\d])(left|l)([_\W\d]|$)|left", re.I)}
_PART = {"arm": re.compile(r"shoulder|elbow|wrist|arm", re.I),
         "leg": re.compile(r"hip|knee|ankle|leg|thigh|shin", re.I),
         "trunk": re.compile(r"waist|torso|chest|trunk|spine", re.I),
         "neck": re.compile(r"neck|head", re.I),
         "eyes": re.compile(r"eye", re.I)}
#: Joints of a hand are not part of an arm chain (shoulder to wrist).
_HAND = re.compile(r"finger|gripper|thumb|index|middle|ring|pinky|little|hand|claw|jaw", re.I)


def _side(name: str) -> str | None:
    r, left = bool(_SIDE["right"].search(name)), bool(_SIDE["left"].search(name))
    return "right" if r and not left else "left" if left and not r else None


def map_roles(joints: list[str]) -> tuple[dict[str, list[str]], list[str]]:
    """Joint roles from names (joints in tree order); returns (roles, unmapped joints)."""
    roles: dict[str, list[str]] = {}
    unmapped = []
    for j in joints:
        role = None
        if _PART["eyes"].search(j):
            role = "eyes"
        elif _HAND.search(j):
            role = None
        elif _PART["arm"].search(j) and _side(j):
            role = f"{_side(j)}_arm"
        elif _PART["leg"].search(j) and _side(j):
            role = f"{_side(j)}_leg"
        elif _PART["trunk"].search(j):
            role = "trunk"
        elif _PART["neck"].search(j):
            role = "neck"
        if role is None:
            unmapped.append(j)
        else:
            roles.setdefault(role, []).append(j)
    return roles, unmapped


def _fixed_urdf(src: Path, base: str | None) -> tuple[str, str, list[dict]]:
    """The URDF text with absolute mesh paths and the base fixed; (text, base, joints)."""
    try:
        tree = ElementTree.parse(src)
    except (ElementTree.ParseError, OSError) as e:
        raise ModelError(f"{src}: not readable as XML ({e}); allowed: a URDF file") from None
    root = tree.getroot()
    if root.tag != "robot":
        raise ModelError(f"{src}: not a robot: root element <{root.tag}>; allowed: a URDF "
                         "(<robot>; an MJCF robot folder is written by hand, docs/robots.md)")
    links = [lk.get("name") for lk in root.iter("link")]
    joints = model_files.urdf_joints(src)
    children = {j["child"] for j in joints}
    roots = [lk for lk in links if lk not in children]
    if len(roots) != 1:
        raise ModelError(f"{src}: {len(roots)} root links ({', '.join(roots)}); allowed: a "
                         "URDF with one kinematic tree")
    top = roots[0]
    # A world link with a floating (or fixed) joint to the robot: drop both, fix the child.
    dropped = [j for j in joints if j["parent"] == top and top == "world"]
    if top == "world":
        if len(dropped) != 1:
            raise ModelError(f"{src}: the world link has {len(dropped)} joints; allowed: one")
        top = dropped[0]["child"]
    base = base or top
    if base not in links:
        raise ModelError(f"{src}: --base {base}: no such link; allowed: {', '.join(links)}")
    if base != top:
        raise ModelError(f"{src}: --base {base}: not the root of the tree; allowed: {top} "
                         "(re-rooting a URDF is not supported)")
    for j in root.findall("joint"):
        if dropped and j.get("name") == dropped[0]["name"]:
            root.remove(j)
    for lk in root.findall("link"):
        if lk.get("name") == "world":
            root.remove(lk)
    for mesh in root.iter("mesh"):
        path = model_files.resolve_mesh(src, mesh.get("filename", ""))
        if path.suffix.lower() not in (".stl", ".obj", ".msh"):
            raise ModelError(f"{src}: mesh {mesh.get('filename')}: MuJoCo cannot read "
                             f"{path.suffix} meshes; allowed: STL, OBJ or MSH meshes")
        mesh.set("filename", str(path))
    # A continuous joint is a hinge to MuJoCo but (cos, sin) to Pinocchio (nq = 2): make it a
    # revolute joint limited to one turn. Effort 0 = none (robot.toml gets a draft limit).
    for j in root.findall("joint"):
        if j.get("type") == "continuous":
            j.set("type", "revolute")
            lim = j.find("limit")
            if lim is None:
                lim = ElementTree.SubElement(j, "limit", effort="0", velocity="0")
            lim.set("lower", f"{-math.pi:.6f}")
            lim.set("upper", f"{math.pi:.6f}")
    # MuJoCo numbers the joints in file order, Pinocchio with each link's children in the
    # alphabetical order of their joints: list the joints alphabetically so both agree.
    listed = root.findall("joint")
    for j in listed:
        root.remove(j)
    for j in sorted(listed, key=lambda e: e.get("name", "")):
        root.append(j)
    bad = [j["name"] for j in joints if j["type"] in ("prismatic", "planar", "floating")
           and j not in dropped]
    if bad:
        raise ModelError(f"{src}: joints {', '.join(bad)} are not hinges; allowed: revolute, "
                         "continuous and fixed joints (cpsim drives hinges)")
    text = ElementTree.tostring(root, encoding="unicode")
    return text, base, [j for j in joints if j not in dropped]


def _roles_file(path: Path, joints: list[str]) -> dict[str, Any]:
    try:
        raw = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
        raise ModelError(f"{path}: not a readable TOML file ({e})") from None
    for role, chain in raw.get("joints", {}).items():
        for j in chain if isinstance(chain, list) else [chain]:
            if j not in joints:
                raise ModelError(f"{path}: joints.{role}: unknown joint {j!r}; allowed: "
                                 + ", ".join(joints))
    return raw


def _toml_value(v: Any) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(v)


def _draft_toml(name: str, base: str, roles: dict[str, list[str]], unmapped: list[str],
                sites: dict[str, tuple[str, str]], no_effort: list[str],
                given: dict[str, Any]) -> str:
    from cpsim.robots.spec import JOINT_ROLES

    out = ["# Draft written by `cpsim robot add`: check every line marked DRAFT.", "",
           "[robot]", f'name = "{name}"', f'description = "{name}, imported by cpsim robot '
           'add"', 'urdf = "robot.urdf"', 'scene = "scene.xml"', f'base = "{base}"',
           "base_pos = [0.0, 0.0, BASE_Z]", "", "[joints]"]
    for role in JOINT_ROLES:
        if role in roles:
            out.append(f"{role} = {_toml_value(roles[role])}")
        else:
            out.append(f"# {role} = []   # DRAFT: no joint's name says {role}")
    if unmapped:
        out.append(f"# Not mapped to a role (hands, grippers, ...): {', '.join(unmapped)}")
    out.append("")
    for sname, (body, note) in sites.items():
        out += [f"[add_sites.{sname}]   # {note}", f'body = "{body}"']
    out += ["", "[sites]"]
    for role, sname in _site_roles(sites).items():
        out.append(f'{role} = "{sname}"')
    for table in ("bodies", "cameras"):
        if table in given:
            out += ["", f"[{table}]"] + [f'{k} = "{v}"' for k, v in given[table].items()]
    if no_effort:
        out += ["", "[torque_limits]   # DRAFT: the URDF gives no effort limit for these"]
        out += [f"{j} = {DRAFT_TORQUE_NM}" for j in no_effort]
    out += ["", "[reach]", "# DRAFT: a grid well inside the arm's reach; `cpsim robot check` "
            "measures it.", "arm_joints = [0, 4]", "plane_fraction = 0.55",
            "spacing_fraction = 0.2", "grid_n = 5", "forward = [1.0, 0.0, 0.0]",
            "up = [0.0, 0.0, 1.0]", ""]
    return "\n".join(out)


def _site_roles(sites: dict[str, tuple[str, str]]) -> dict[str, str]:
    out = {}
    for sname in sites:
        side, kind = sname.split("_")[0], sname.split("_")[1]
        out[f"{side}_{kind}"] = sname
    return out


def _subtree_tip(joints: list[dict], link: str) -> str:
    """The deepest link fixed to ``link`` (a hand's palm or tool link)."""
    fixed = {j["parent"]: j["child"] for j in joints if j["type"] == "fixed"}
    seen = 0
    while link in fixed and seen < 10:
        link, seen = fixed[link], seen + 1
    return link


def add_robot(source: str, out: Path, base: str | None = None,
              roles_file: Path | None = None) -> dict[str, Any]:
    """Write a robot folder at ``out`` from ``source``; returns the summary's numbers."""
    if out.exists() and any(out.iterdir()):
        raise ModelError(f"{out}: exists and is not empty; allowed: a new folder")
    src = (model_files.resolve_model_path(Path.cwd(), source, "SOURCE")
           if source.startswith(model_files.ERD_PREFIX) else Path(source))
    if not src.is_file():
        raise ModelError(f"{source}: no such file; allowed: a URDF or MJCF file")
    text, base, joints = _fixed_urdf(src, base)
    hinges = [j["name"] for j in joints if j["type"] in ("revolute", "continuous")]
    if not hinges:
        raise ModelError(f"{src}: no revolute joints; allowed: a robot with hinges")
    given = _roles_file(roles_file, hinges) if roles_file else {}
    roles, unmapped = map_roles(hinges)
    if "joints" in given:
        roles = {**roles, **given["joints"]}
        mapped = {j for chain in roles.values() for j in chain}
        unmapped = [j for j in hinges if j not in mapped]
    child = {j["name"]: j["child"] for j in joints}
    sites: dict[str, tuple[str, str]] = {}
    for side in ("right", "left"):
        chain = roles.get(f"{side}_arm")
        if chain:
            sites[f"{side}_shoulder_site"] = (child[chain[0]], "DRAFT: origin of the first "
                                              "arm joint's link")
            tip = _subtree_tip(joints, child[chain[-1]])
            sites[f"{side}_hand_site"] = (tip, "DRAFT: at the hand link's origin")
            sites[f"{side}_fingertip_site"] = (tip, "DRAFT: move it to the fingertip "
                                               "(pos = [x, y, z] in the link frame)")
    efforts = {j["name"]: j["effort"] for j in joints}
    no_effort = [j for j in hinges if not efforts.get(j)]
    name = re.sub(r"[^A-Za-z0-9_]+", "_", out.name) or "robot"
    toml = _draft_toml(name, base, roles, unmapped, sites, no_effort, given)

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        (tmp / "robot.urdf").write_text(text, encoding="utf-8")
        template = Path(__file__).parent / "scene_template.xml"
        shutil.copy(template, tmp / "scene.xml")
        (tmp / "robot.toml").write_text(toml.replace("BASE_Z", "1.0"), encoding="utf-8")
        summary = _check_and_place(tmp)
        (tmp / "robot.toml").write_text(toml.replace("BASE_Z", f"{summary['base_z']:.3f}"),
                                        encoding="utf-8")
        (tmp / "README.md").write_text(_readme(name, src, summary), encoding="utf-8")
        summary.update(roles=roles, unmapped=unmapped, no_effort=no_effort, source=str(src),
                       base=base, n_hinges=len(hinges))
        summary.update(_final_check(tmp))
        tmp.chmod(0o755)  # mkdtemp makes it private
        if out.exists():
            out.rmdir()
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return summary


def _check_and_place(folder: Path) -> dict[str, Any]:
    """Compile once with the base at 1 m to find how high it must be for the feet to clear."""
    import mujoco
    import numpy as np

    from cpsim.robot import load_robot
    from cpsim.robots.spec import read_spec

    robot = load_robot(robot=read_spec(folder))
    m, d = robot.mj_model, robot.mj_data
    mujoco.mj_kinematics(m, d)
    lowest = np.inf
    for g in range(m.ngeom):
        if m.geom_bodyid[g] == 0:
            continue
        if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
            mid = m.geom_dataid[g]
            v = m.mesh_vert[m.mesh_vertadr[mid]:m.mesh_vertadr[mid] + m.mesh_vertnum[mid]]
            z = (v @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g])[:, 2].min()
        else:
            z = d.geom_xpos[g][2] - m.geom_rbound[g]
        lowest = min(lowest, float(z))
    base_z = 1.0 - lowest + FLOOR_CLEARANCE_M if np.isfinite(lowest) else 1.0
    return {"base_z": max(base_z, 0.3), "dof": len(robot.joint_names),
            "mass_kg": float(m.body_subtreemass[m.body(robot.spec.base).id])}


def _final_check(folder: Path) -> dict[str, Any]:
    from cpsim.robot import load_robot
    from cpsim.robots.checks import consistency, reachability
    from cpsim.robots.spec import read_spec

    robot = load_robot(robot=read_spec(folder))
    return {"consistency": consistency(robot), "reach": reachability(robot)}


def _readme(name: str, src: Path, summary: dict[str, Any]) -> str:
    return (f"# {name}\n\nImported by `cpsim robot add` from `{src}`.\n\n"
            "- `robot.urdf`: the source with absolute mesh paths (the meshes stay where they "
            "are installed) and the base fixed.\n- `scene.xml`: floor, lights, stand and "
            "cameras (cpsim's template).\n- `robot.toml`: a draft; every line marked DRAFT "
            "needs a look (docs/robots.md).\n\n"
            f"Base at {summary['base_z']:.3f} m: the lowest point "
            f"{FLOOR_CLEARANCE_M * 100:.0f} cm above the floor.\n")
