"""A robot's joints grouped into limbs, from its kinematic tree.

A *limb* is an unbranched chain of joints: it starts at a joint whose parent
is the floating base or a branching joint (one with several child joints) and
goes on while each joint has exactly one child. A quadruped's legs, a
humanoid's legs, arms and waist come out as one limb each, whatever the joints
are called. A limb that carries a contact frame is named after its contacts
(``FL``, ``left_foot``); any other after the body its last joint moves
(``torso_link``, ``left_wrist_yaw_link``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

if TYPE_CHECKING:
    from layered_locomotion.robots.model import RobotModel


class JointGroup(NamedTuple):
    """One limb.

    Attributes:
        name: the limb's contacts joined by ``+``, or its end body's name.
        joints: joint names, root to tip.
        indices: positions of ``joints`` in ``RobotModel.joint_names`` (and in a
            joint torque vector).
        contacts: names of the contacts the limb carries (may be empty).
    """

    name: str
    joints: tuple[str, ...]
    indices: tuple[int, ...]
    contacts: tuple[str, ...]


def limb_chains(parents: Sequence[int], *, root: int) -> list[list[int]]:
    """Split a kinematic tree into unbranched chains.

    Args:
        parents: parent index of each joint (Pinocchio's ``model.parents``:
            joint 0 is the universe, parents precede their children).
        root: the floating-base joint; it and its ancestors belong to no chain.

    Returns:
        Chains of joint indices, root to tip, ordered by their first joint.
    """
    children: dict[int, list[int]] = {}
    for joint in range(root + 1, len(parents)):
        children.setdefault(parents[joint], []).append(joint)
    chains: list[list[int]] = []
    chain_of: dict[int, int] = {}
    for joint in range(root + 1, len(parents)):
        parent = parents[joint]
        if parent in chain_of and len(children[parent]) == 1:
            chains[chain_of[parent]].append(joint)
            chain_of[joint] = chain_of[parent]
        else:
            chain_of[joint] = len(chains)
            chains.append([joint])
    return chains


def joint_groups(robot: RobotModel) -> tuple[JointGroup, ...]:
    """The limbs of ``robot`` (every joint of ``robot.joint_names`` in one)."""
    import pinocchio as pin

    model = robot.pin_model
    position = {name: index for index, name in enumerate(robot.joint_names)}
    root = model.parents.tolist().index(0, 1) if model.njoints > 1 else 0  # the free joint: the universe's child
    carried: dict[int, list[str]] = {}
    for name, frame in zip(robot.contact_names, robot.contact_frame_ids):
        carried.setdefault(int(model.frames[frame].parentJoint), []).append(name)
    groups = []
    for chain in limb_chains(model.parents.tolist(), root=root):
        joints = tuple(model.names[j] for j in chain if model.names[j] in position)
        if not joints:
            continue
        contacts = tuple(name for j in chain for name in carried.get(j, ()))
        if contacts:
            label = "+".join(contacts)
        else:
            bodies = [f.name for f in model.frames if f.parentJoint == chain[-1] and f.type == pin.FrameType.BODY]
            label = bodies[0] if bodies else joints[-1]
        groups.append(JointGroup(label, joints, tuple(position[name] for name in joints), contacts))
    return tuple(groups)


def robot_joint_groups(robot: object) -> tuple[JointGroup, ...]:
    """:func:`joint_groups` of a stack's robot config that has a model
    (``robot_model()``); ``()`` for one without joints (the floating mass)."""
    model = getattr(robot, "robot_model", None)
    return joint_groups(model()) if callable(model) else ()
