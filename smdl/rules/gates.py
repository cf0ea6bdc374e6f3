"""SM001-SM005, the gate findings: the file cannot be read, is not parsed, or breaks the schema.

One module defines all five, so every stage and dialect that reports one (reading,
each dialect's parser, the schema, the YAML form, composition) imports it from here.
A gate finding makes later checks skip the file, so it is never hidden by ``--select``,
``--ignore`` or an inline ``# smdl: ignore`` (see :func:`smdl.validate.pipeline.suppressed`).
"""

from __future__ import annotations

from smdl.rules import define
from smdl.rules.diagnostics import ERROR

UNREADABLE = define(
    "SM001",
    "unreadable-file",
    ERROR,
    "File cannot be read or is not UTF-8 text",
    """
    The file could not be opened, or its bytes are not UTF-8. TOML files must be
    UTF-8; a UTF-8 byte order mark at the start is accepted and ignored.

    Bad:
        (a file saved as Latin-1: `sm_id = "d\\xe9mo"`)

    Good:
        sm_id = "démo"   # saved as UTF-8
    """,
)

SYNTAX = define(
    "SM002",
    "toml-syntax",
    ERROR,
    "TOML syntax error",
    """
    The file is not valid TOML, so nothing else in it can be checked. The position is
    the parser's; common causes are a missing quote, a key defined twice and a table
    header written twice.

    Bad:
        sm_id = "pick_and_place
        states = ["A"]

    Good:
        sm_id = "pick_and_place"
        states = ["A"]
    """,
)

MISSING_KEY = define(
    "SM003",
    "missing-key",
    ERROR,
    "Required key missing",
    """
    A key the language requires is not there. At the top level these are `sm_id`,
    `states`, `outcomes` and `state_descriptions`; every state description needs
    `state_module_name`, `state_class_name` and `transitions`.

    Bad:
        [state_descriptions.PICK]
        state_module_name = "mdr_manipulation_behaviours.pick"
        [state_descriptions.PICK.transitions]
        succeeded = "DONE"

    Good:
        [state_descriptions.PICK]
        state_module_name = "mdr_manipulation_behaviours.pick"
        state_class_name = "Pick"
        [state_descriptions.PICK.transitions]
        succeeded = "DONE"
    """,
)

WRONG_TYPE = define(
    "SM004",
    "wrong-type",
    ERROR,
    "Value of the wrong type or form",
    """
    A value has the wrong TOML type (a string where a boolean is expected, a table
    where an array is expected) or the wrong form (an empty name, a module path that
    is not a dotted Python name).

    Bad:
        initial_state = "yes"
        state_module_name = "mdr_perception_behaviours. perceive_planes"

    Good:
        initial_state = true
        state_module_name = "mdr_perception_behaviours.perceive_planes"
    """,
)

UNKNOWN_KEY = define(
    "SM005",
    "unknown-key",
    ERROR,
    "Unknown key",
    """
    A key the language does not know. It is usually a typo, and the state machine
    loader would silently ignore it: a misspelt `initial_state` leaves the machine
    without its initial state. Arguments of a state belong in its `arguments` table.

    Bad:
        [state_descriptions.GO_TO_TABLE]
        initial_sate = true

    Good:
        [state_descriptions.GO_TO_TABLE]
        initial_state = true
    """,
)
