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
