# parent: pick_bottle.yaml
# A child spec: loaded over pick_bottle.yaml (`--parent pick_bottle.yaml`), it drops
# FIND_OBJECT, grasps from the top, and hands the bottle over.
sm_id: pick_bottle_lucy
states: [HANDOVER]
state_descriptions:
    - state:
        name: FIND_OBJECT
        remove: true
    - state:
        name: GO_TO_TABLE
        transitions:
            - transition:
                name: succeeded
                state: GRASP_OBJECT
    - state:
        name: GRASP_OBJECT
        transitions:
            - transition:
                name: succeeded
                state: HANDOVER
        arguments:
            - argument:
                name: grasp_type
                value: top
    - state:
        name: HANDOVER
        state_module_name: mdr_manipulation_behaviours.hand_over
        state_class_name: HandOver
        transitions:
            - transition:
                name: succeeded
                state: DONE
            - transition:
                name: failed
                state: FAILED
