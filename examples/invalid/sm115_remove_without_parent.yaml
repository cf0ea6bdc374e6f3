# expect: SM115:16:9
sm_id: pick_bottle_lucy
states: [GO_TO_TABLE]
outcomes: [DONE]
state_descriptions:
    - state:
        name: GO_TO_TABLE
        state_module_name: mdr_navigation_behaviours.move_base
        state_class_name: MoveBase
        transitions:
            - transition:
                name: succeeded
                state: DONE
    - state:
        name: FIND_OBJECT
        remove: true
