# parent: ../yaml/pick_bottle.yaml
# expect: SM117:10:9
# GO_TO_TABLE.succeeded (written in the parent) still leads to FIND_OBJECT.
sm_id: pick_bottle_fast
states: []
outcomes: []
state_descriptions:
    - state:
        name: FIND_OBJECT
        remove: true
