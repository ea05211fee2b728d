"""The deterministic translators of the benchmark domains, one per registry name.

Each benchmark domain gets primitives a robot engineer would write (``pick``/``place`` for
blocks, ``move``/``pick``/``place`` for the gripper robots, ``pick``/``place``/``fill``/
``pour``/``shake``/``empty``/``clean`` for the barman), mapped from its action schemas.
Which benchmark domain a task's domain is, is ``nsplan.domains.identify``'s answer (the
same one every stage gets): a reformatted or renamed copy gets its translator, an edited one
the generic translator.
"""

from __future__ import annotations

from nsplan.robot.primitives import ActionRule, Primitive, PrimitiveSet

_BLOCK_PRIMS = (
    Primitive("pick", ("block",), "grasp a clear block and lift it (from a block or the table)"),
    Primitive("place", ("block", "target"), "put the held block on a block or a table position"),
)

BLOCKSWORLD_NEW = PrimitiveSet(
    "blocksworld-new",
    _BLOCK_PRIMS,
    {
        "pick-up": ActionRule("pick", (0,)),
        "unstack": ActionRule("pick", (0,)),
        "put-down": ActionRule("place", (0, 1)),
        "stack": ActionRule("place", (0, 1)),
    },
)

BLOCKSWORLD = PrimitiveSet(
    "blocksworld",
    _BLOCK_PRIMS,
    {
        "pick-up": ActionRule("pick", (0,)),
        "unstack": ActionRule("pick", (0,)),
        "put-down": ActionRule("place", (0, "table")),
        "stack": ActionRule("place", (0, 1)),
    },
    literals=("table",),
)

GRIPPER_NEW = PrimitiveSet(
    "gripper-new",
    (
        Primitive("move", ("robot", "room"), "drive a robot to a room"),
        Primitive("pick", ("ball", "gripper"), "pick a ball up with a free gripper"),
        Primitive("place", ("ball", "room"), "drop a carried ball in the robot's room"),
    ),
    {
        "move": ActionRule("move", (0, 2)),
        "pick": ActionRule("pick", (1, 3)),
        "drop": ActionRule("place", (1, 2)),
    },
)

GRIPPER = PrimitiveSet(
    "gripper",
    (
        Primitive("move", ("room",), "drive the robot to a room"),
        Primitive("pick", ("ball", "gripper"), "pick a ball up with a free gripper"),
        Primitive("place", ("ball", "room"), "drop a carried ball in the robot's room"),
    ),
    {
        "move": ActionRule("move", (1,)),
        "pick": ActionRule("pick", (0, 2)),
        "drop": ActionRule("place", (0, 1)),
    },
)

_BARMAN_PRIMS = (
    Primitive("pick", ("container", "hand"), "grasp a container standing on the table"),
    Primitive("place", ("container", "target"), "put a held container back on the table"),
    Primitive("fill", ("shot", "dispenser"), "fill a held shot glass at a dispenser"),
    Primitive("pour", ("source", "destination"), "pour a held container into another one"),
    Primitive("shake", ("shaker",), "shake the held shaker to mix its cocktail"),
    Primitive("empty", ("container",), "empty a held container"),
    Primitive("clean", ("container",), "clean a held empty container"),
)

_BARMAN_RULES = {
    "grasp": ActionRule("pick", (1, 0)),
    "leave": ActionRule("place", (1, "table")),
    "fill-shot": ActionRule("fill", (0, 4)),
    "refill-shot": ActionRule("fill", (0, 4)),
    "empty-shot": ActionRule("empty", (1,)),
    "clean-shot": ActionRule("clean", (0,)),
    "pour-shot-to-clean-shaker": ActionRule("pour", (0, 2)),
    "pour-shot-to-used-shaker": ActionRule("pour", (0, 2)),
    "empty-shaker": ActionRule("empty", (1,)),
    "clean-shaker": ActionRule("clean", (2,)),
    "shake": ActionRule("shake", (3,)),
    "pour-shaker-to-shot": ActionRule("pour", (3, 1)),
}

BARMAN_NEW = PrimitiveSet("barman-new", _BARMAN_PRIMS, _BARMAN_RULES, literals=("table",))
BARMAN = PrimitiveSet("barman", _BARMAN_PRIMS, _BARMAN_RULES, literals=("table",))

#: The deterministic translators, by benchmark domain name (an explicit registry).
DOMAIN_PRIMITIVES: dict[str, PrimitiveSet] = {
    s.name: s for s in (BLOCKSWORLD_NEW, BLOCKSWORLD, GRIPPER_NEW, GRIPPER, BARMAN_NEW, BARMAN)
}
