# parent: ../yaml/pick_bottle.yaml
# expect: SM116:10:9
sm_id: pick_bottle_fast
states: []
outcomes: []
state_descriptions:
    - state:
        name: FIND_OBJECT
        remove: true
        state_class_name: LocateObject
    - state:
        name: GO_TO_TABLE
        transitions:
            - transition:
                name: succeeded
                state: GRASP_OBJECT
