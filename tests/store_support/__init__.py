"""Specs and fake states for the run store's tests."""

SPEC = '''sm_id = "counter"
states = ["A", "GATE", "C"]
outcomes = ["DONE"]
success_outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "store_support.states"
state_class_name = "Count"
initial_state = true
[state_descriptions.A.transitions]
again = "A"
next = "GATE"

[state_descriptions.GATE]
state_module_name = "store_support.states"
state_class_name = "Gate"
[state_descriptions.GATE.transitions]
next = "C"

[state_descriptions.C]
state_module_name = "store_support.states"
state_class_name = "Count"
[state_descriptions.C.arguments]
every = 6
[state_descriptions.C.transitions]
again = "C"
next = "DONE"
'''

NESTED = '''sm_id = "nested_counter"
states = ["OUTER", "LAST"]
outcomes = ["DONE"]

[state_descriptions.OUTER]
initial_state = true
transitions = { FINISHED = "LAST" }

[state_descriptions.OUTER.machine]
states = ["A"]
outcomes = ["FINISHED"]

[state_descriptions.OUTER.machine.state_descriptions.A]
state_module_name = "store_support.states"
state_class_name = "Count"
initial_state = true
transitions = { again = "A", next = "FINISHED" }

[state_descriptions.LAST]
state_module_name = "store_support.states"
state_class_name = "Count"
arguments = { every = 1 }
transitions = { next = "DONE" }
'''

# A gate inside a nested machine: A counts to 3 at the root, then OUTER runs B (to 6) and GATE.
NESTED_GATE = '''sm_id = "nested_gate"
states = ["A", "OUTER", "LAST"]
outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "store_support.states"
state_class_name = "Count"
initial_state = true
transitions = { again = "A", next = "OUTER" }

[state_descriptions.OUTER]
transitions = { FINISHED = "LAST" }

[state_descriptions.OUTER.machine]
states = ["B", "GATE", "C"]
outcomes = ["FINISHED"]

[state_descriptions.OUTER.machine.state_descriptions.B]
state_module_name = "store_support.states"
state_class_name = "Count"
initial_state = true
transitions = { again = "B", next = "GATE" }

[state_descriptions.OUTER.machine.state_descriptions.GATE]
state_module_name = "store_support.states"
state_class_name = "Gate"
transitions = { next = "C" }

[state_descriptions.OUTER.machine.state_descriptions.C]
state_module_name = "store_support.states"
state_class_name = "Count"
arguments = { every = 1 }
transitions = { next = "FINISHED" }

[state_descriptions.LAST]
state_module_name = "store_support.states"
state_class_name = "Count"
arguments = { every = 1 }
transitions = { next = "DONE" }
'''

# A gate as a branch of a concurrence: A counts to 3, BOTH runs GATE beside TICK, then LAST.
CONCURRENT_GATE = '''sm_id = "concurrent_gate"
states = ["A", "BOTH", "LAST"]
outcomes = ["DONE", "FAILED"]

[state_descriptions.A]
state_module_name = "store_support.states"
state_class_name = "Count"
initial_state = true
transitions = { again = "A", next = "BOTH" }

[state_descriptions.BOTH]
transitions = { passed = "LAST", failed = "FAILED" }

[state_descriptions.BOTH.concurrence]
default_outcome = "failed"

[state_descriptions.BOTH.concurrence.branches.GATE]
state_module_name = "store_support.states"
state_class_name = "Gate"

[state_descriptions.BOTH.concurrence.branches.TICK]
state_module_name = "store_support.states"
state_class_name = "Tick"

[state_descriptions.BOTH.concurrence.outcome_map]
passed = { GATE = "next", TICK = "next" }

[state_descriptions.LAST]
state_module_name = "store_support.states"
state_class_name = "Count"
arguments = { every = 1 }
transitions = { next = "DONE" }
'''

# mas_execution_manager's way: a state that calls save_current_state() when save_sm_state is set.
MAS = '''sm_id = "mas_saver"
states = ["A", "SAVER", "C"]
outcomes = ["DONE"]

[state_descriptions.A]
state_module_name = "store_support.states"
state_class_name = "Count"
initial_state = true
transitions = { again = "A", next = "SAVER" }

[state_descriptions.SAVER]
state_module_name = "store_support.states"
state_class_name = "Saver"
transitions = { next = "C" }

[state_descriptions.C]
state_module_name = "store_support.states"
state_class_name = "Count"
arguments = { every = 1 }
transitions = { next = "DONE" }
'''
