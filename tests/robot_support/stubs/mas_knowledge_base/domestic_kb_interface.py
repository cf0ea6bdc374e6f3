"""Stub of the mas knowledge base interface, over the fake robot's world model."""

import fakeros


class DomesticKBInterface:
    def __init__(self, *args, **kwargs):
        self.model = fakeros.world.robot_for().model
        self.robot_name = self.model.robot_name

    def get_robot_location(self, robot_name):
        return self.model.robot_location

    def get_surface_name(self, surface_prefix):
        return self.model.surface_named(surface_prefix)

    def get_surface_object_map(self, surface_prefix):
        """Surface name -> names of the objects the robot has perceived on it."""
        return {
            surface: list(objects) for surface, objects in self.model.perceived.items()
            if surface.startswith(str(surface_prefix))
        }

    def get_surface_object_pose_map(self, surface_objects, obj_type):
        return {
            surface: {name: self.model.poses[name] for name in names if name in self.model.poses}
            for surface, names in surface_objects.items()
        }

    def is_surface_empty(self, surface_prefix):
        return not any(self.get_surface_object_map(surface_prefix).values())

    def insert_obj_instance(self, name, obj):
        self.model.instances[name] = obj

    def get_obj_instance(self, name, obj_type):
        return self.model.instances.get(name)

    def insert_facts(self, facts):
        self.model.facts.extend(facts)

    def remove_facts(self, facts):
        for fact in facts:
            if fact in self.model.facts:
                self.model.facts.remove(fact)
