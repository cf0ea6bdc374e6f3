"""Stub of the mas ontology interface (no ontology: every query answers nothing)."""


class DomesticOntologyInterface:
    def __init__(self, ontology_url="", class_prefix=""):
        self.ontology_url = ontology_url
        self.class_prefix = class_prefix

    def get_class_hierarchy(self, *args, **kwargs):
        return {}
