"""Legacy YAML, step 2: the list-of-wrappers form -> the neutral (TOML-shaped) document.

``state_descriptions`` is a list of ``- state:`` wrappers, and transitions and
arguments are lists of ``- transition:`` / ``- argument:`` wrappers; the neutral
document has tables keyed by name instead. Problems of the wrapper form itself are
reported here, at the YAML node that is wrong, under the neutral key path they spoil
(so later stages treat that part as unsound and say nothing more about it); problems
of the values (a module name with a space, a missing class) are left to the schema.

The same walk, given a :class:`Spans`, records where every neutral key path is
written; the locator runs it only when a finding needs a position.
"""

from __future__ import annotations

from yaml.nodes import MappingNode, ScalarNode, SequenceNode  # type: ignore[import-untyped]

from smdl import rules
from smdl.language.dialects.yaml_load import Builder, duplicate_key, node_span
from smdl.rules.diagnostics import KEY, VALUE, name
from smdl.rules.fixes import rename
from smdl.rules.gates import MISSING_KEY, UNKNOWN_KEY, WRONG_TYPE
from smdl.rules.suggest import closest, did_you_mean

STATE_KEYS = ("name", "state_module_name", "state_class_name", "transitions", "arguments", "remove")
TRANSITION_KEYS = ("name", "state")
ARGUMENT_KEYS = ("name", "value")
_NULL = "tag:yaml.org,2002:null"
_STR = "tag:yaml.org,2002:str"


class Spans:
    """Where neutral key paths are written: nodes for the key, the value and the "table"."""

    __slots__ = ("keys", "values", "tables")

    def __init__(self):
        self.keys: dict = {}
        self.values: dict = {}
        self.tables: dict = {}


class Form:
    """One walk over a composed document (see the module docstring)."""

    def __init__(self, text: str, spans: Spans | None = None):
        self.builder = Builder(text)
        self.spans = spans
        self.diagnostics: list = []
        self.misindented = ""  # the finding of the entry being unwrapped, reported under its key
        self.later = False  # recording a later copy (a state described again): its positions win

    def report_misindented(self, key, node):
        if self.misindented:
            self.problem(WRONG_TYPE, self.misindented, key, node, anchor=KEY)
            self.misindented = ""

    # -- helpers ------------------------------------------------------------------

    def problem(self, rule, message, key, node, end=None, anchor=VALUE, fix=()):
        self.diagnostics.append(rule(message, key, anchor, position=node_span(node, end), fix=fix))

    def items(self, node: MappingNode):
        """``(key, key_node, value_node)`` of a mapping; a duplicate key stops the file (SM002)."""
        out, seen = [], set()
        for key_node, value_node in node.value:
            key = self.builder.key(key_node)
            if key in seen:
                raise duplicate_key(key_node, key)
            seen.add(key)
            out.append((key, key_node, value_node))
        return out

    def record(self, path, key_node=None, value_node=None, table_node=None):
        spans = self.spans
        if spans is None:
            return
        if self.later:  # what a later copy gives is what is used: point there
            if key_node is not None:
                spans.keys[path] = key_node
            if value_node is not None:
                spans.values[path] = value_node
            if table_node is not None:
                spans.tables[path] = table_node
            return
        if key_node is not None:
            spans.keys.setdefault(path, key_node)
        if value_node is not None:
            spans.values.setdefault(path, value_node)
        if table_node is not None:
            spans.tables.setdefault(path, table_node)

    def plain(self, path, node):
        """A value as YAML gives it (arguments, names): built, and recorded when asked."""
        value = self.builder.value(node)
        if self.spans is not None:
            self._record_plain(path, node)
        return value

    def _record_plain(self, path, node):
        stack = [(path, node)]
        while stack:
            path, node = stack.pop()
            if self.later:
                self.spans.values[path] = node
            else:
                self.spans.values.setdefault(path, node)
            if isinstance(node, SequenceNode):
                stack.extend((path + (i,), item) for i, item in enumerate(node.value))
            elif isinstance(node, MappingNode):
                for key_node, value_node in node.value:
                    if isinstance(key_node, ScalarNode):
                        self.spans.keys.setdefault(path + (key_node.value,), key_node)
                        stack.append((path + (key_node.value,), value_node))

    # -- the document -------------------------------------------------------------

    def document(self, root) -> dict:
        if root is None:
            return {}
        if not isinstance(root, MappingNode):
            self.problem(WRONG_TYPE, f"A spec is a YAML mapping of `sm_id`, `states`... at the top level, not {_kind(root)}", (), root)
            return {}
        document: dict = {}
        for key, key_node, value_node in self.items(root):
            path = (key,)
            self.record(path, key_node, value_node, key_node)
            if key == "state_descriptions":
                document[key] = self.descriptions(value_node)
            elif key == "arguments":
                document[key] = self.arguments(path, value_node, "the machine")
            else:
                document[key] = self.plain(path, value_node)
        return document

    def descriptions(self, node) -> dict:
        path = ("state_descriptions",)
        if not isinstance(node, SequenceNode):
            self.problem(WRONG_TYPE, f"`state_descriptions` must be a list of `- state:` entries, not {_kind(node)}", path, node)
            return {}
        out: dict = {}
        lines: dict = {}
        for index, entry in enumerate(node.value):
            found = self.state_entry(index, entry, later=self._described(entry, out))
            if found is None:
                continue
            state_name, name_node, body = found
            if state_name in out:
                message = (
                    f"State {name(state_name)} is described twice (first at line {lines[state_name]}); "
                    "this description is merged into the first, as mas_execution_manager's loader did: "
                    "its module, class, transitions and arguments replace the first's "
                    "(in a file given as the parent, the loader kept this description alone)"
                )
                self.problem(rules.get("SM110"), message, path + (index,), name_node)
                _merge_into(out[state_name], body)
                continue
            if not out:
                body["initial_state"] = True  # SMACH made the first added state initial
                self.record(path + (state_name, "initial_state"), name_node, name_node)
            out[state_name] = body
            lines[state_name] = name_node.start_mark.line + 1
        return out

    def unwrap(self, entry, word, where, diag_key):
        """The items under ``- word:`` of a list entry, or None (reported) when unreadable."""
        if not isinstance(entry, MappingNode):
            self.problem(WRONG_TYPE, f"Each entry of {where} must be a `- {word}:` mapping, not {_kind(entry)}", diag_key, entry)
            return None, entry
        items = self.items(entry)
        wrapper = next((item for item in items if item[0] == word), None)
        others = [item for item in items if item[0] != word]
        if wrapper is None:
            for key, key_node, _ in others:
                hint = did_you_mean(key, [word]) or f"; write the entry as `- {word}:` with its keys indented under it"
                self.problem(UNKNOWN_KEY, f"Unknown key {name(key)} in an entry of {where}{hint}", diag_key, key_node, anchor=KEY)
            if not others:
                self.problem(MISSING_KEY, f"An entry of {where} is empty; write `- {word}:`", diag_key, entry)
            return None, entry
        _, wrapper_key, inner = wrapper
        if others and (_is_null(inner) or isinstance(inner, MappingNode)):
            # Misindented: YAML reads the keys as siblings of `word:`. Report once, read them as meant.
            keys = ", ".join(f"`{key}`" for key, _, _ in others)
            empty = f"`{word}:` is empty and " if _is_null(inner) else ""
            verb = "sits" if len(others) == 1 else "sit"
            self.misindented = f"{empty}{keys} {verb} beside `{word}:` instead of under it: indent {'it' if len(others) == 1 else 'them'} below `{word}:`"
            inner_items = self.items(inner) if isinstance(inner, MappingNode) else []
            inner_keys = {key for key, _, _ in inner_items}
            for key, key_node, _ in others:
                if key in inner_keys:
                    raise duplicate_key(key_node, key)
            return inner_items + others, wrapper_key
        if not isinstance(inner, MappingNode):
            self.problem(WRONG_TYPE, f"`{word}:` must be a mapping of the {word}'s keys, not {_kind(inner)}", diag_key, inner)
            return None, wrapper_key
        return self.items(inner), wrapper_key

    def name_of(self, items, word, where, diag_key, anchor_node):
        """The ``name:`` of a wrapper's items: ``(name, node)`` or None (reported)."""
        found = next((item for item in items if item[0] == "name"), None)
        if found is None:
            self.problem(MISSING_KEY, f"A `- {word}:` entry of {where} has no `name`", diag_key, anchor_node)
            return None
        node = found[2]
        if not isinstance(node, ScalarNode) or node.tag != _STR or not node.value:
            message = f"The `name` of {_article(word)} must be a non-empty string, not {_kind(node)}{_quote_hint(node)}"
            self.problem(WRONG_TYPE, message, diag_key, node)
            return None
        return node.value, node

    def _described(self, entry, out) -> bool:
        """Whether ``entry`` describes a state already described (a quick look at its `name:`)."""
        inner = entry.value if isinstance(entry, MappingNode) else ()
        for key_node, value_node in inner:
            if isinstance(key_node, ScalarNode) and key_node.value == "state" and isinstance(value_node, MappingNode):
                for name_key, name_value in value_node.value:
                    if isinstance(name_key, ScalarNode) and name_key.value == "name" and isinstance(name_value, ScalarNode):
                        return name_value.value in out
        return False

    def state_entry(self, index, entry, later=False):
        self.later = later
        try:
            return self._state_entry(index, entry)
        finally:
            self.later = False

    def _state_entry(self, index, entry):
        base = ("state_descriptions",)
        items, anchor = self.unwrap(entry, "state", "`state_descriptions`", base)
        if items is None:
            return None
        named = self.name_of(items, "state", "`state_descriptions`", base, anchor)
        if named is None:
            self.report_misindented(base, anchor)
            return None
        state_name, name_node = named
        path = base + (state_name,)
        body: dict = {}
        self.report_misindented(path, anchor)
        if self.spans is not None and path not in self.spans.tables:
            self.record(path, name_node, name_node, name_node)
        for key, key_node, value_node in items:
            if key == "name":
                continue
            key_path = path + (key,)
            self.record(key_path, key_node, value_node, key_node)
            if key == "transitions":
                body[key] = self.transitions(key_path, value_node, state_name)
            elif key == "arguments":
                body[key] = self.arguments(key_path, value_node, f"state {name(state_name)}")
            elif key == "initial_state":
                hint = "; in YAML specs the first state described is the initial state"
                self.problem(UNKNOWN_KEY, f"Unknown key `initial_state` in state {name(state_name)}{hint}", key_path, key_node, anchor=KEY)
            else:  # the schema judges the rest, an unknown key included (SM005 with did-you-mean)
                body[key] = self.plain(key_path, value_node)
        return state_name, name_node, body

    def transitions(self, path, node, state_name) -> dict:
        where = f"the transitions of state {name(state_name)}"
        if not isinstance(node, SequenceNode):
            self.problem(WRONG_TYPE, f"`transitions` must be a list of `- transition:` entries, not {_kind(node)}", path, node)
            return {}
        out: dict = {}
        for entry in node.value:
            items, anchor = self.unwrap(entry, "transition", where, path)
            if items is None:
                continue
            self.report_misindented(path, anchor)
            named = self.name_of(items, "transition", where, path, anchor)
            if named is None:
                continue
            outcome, name_node = named
            key = path + (outcome,)
            self.check_keys(items, TRANSITION_KEYS, "transition", key)
            target = next((item for item in items if item[0] == "state"), None)
            if target is None:
                self.problem(MISSING_KEY, f"Transition {name(outcome)} of state {name(state_name)} has no `state:` target", key, name_node)
                continue
            again = outcome in out
            if again:
                message = f"Transition {name(outcome)} of state {name(state_name)} is given twice; this one is used, as the original loader did"
                self.problem(rules.get("SM110"), message, key, name_node)
            value_node = target[2]
            if not (isinstance(value_node, ScalarNode) and value_node.tag == _STR):
                message = (
                    f"The `state:` of transition {name(outcome)} must be a state or outcome name, "
                    f"not {_kind(value_node)}{_quote_hint(value_node)}"
                )
                self.problem(WRONG_TYPE, message, key, value_node)
                continue
            later, self.later = self.later, self.later or again
            self.record(key, name_node, value_node, anchor)
            self.later = later
            out[outcome] = value_node.value
        return out

    def arguments(self, path, node, owner) -> dict:
        where = f"the arguments of {owner}"
        if not isinstance(node, SequenceNode):
            self.problem(WRONG_TYPE, f"`arguments` must be a list of `- argument:` entries, not {_kind(node)}", path, node)
            return {}
        out: dict = {}
        for entry in node.value:
            items, anchor = self.unwrap(entry, "argument", where, path)
            if items is None:
                continue
            self.report_misindented(path, anchor)
            named = self.name_of(items, "argument", where, path, anchor)
            if named is None:
                continue
            argument, name_node = named
            key = path + (argument,)
            self.check_keys(items, ARGUMENT_KEYS, "argument", key)
            value = next((item for item in items if item[0] == "value"), None)
            if value is None:
                message = f"Argument {name(argument)} of {owner} has no `value` (write `value:` with nothing after it for null)"
                self.problem(MISSING_KEY, message, key, name_node)
                continue
            again = argument in out
            if again:
                self.problem(rules.get("SM110"), f"Argument {name(argument)} of {owner} is given twice; this one is used, as the original loader did", key, name_node)
            later, self.later = self.later, self.later or again
            self.record(key, name_node, None, anchor)
            out[argument] = self.plain(key, value[2])
            self.later = later
        return out

    def check_keys(self, items, allowed, word, key):
        for item_key, key_node, _ in items:
            if item_key not in allowed:
                meant = closest(item_key, allowed)
                hint = f"; did you mean {name(meant)}?" if meant is not None else ""
                fix = rename(item_key, meant) if meant is not None and all(meant != k for k, _, _ in items) else ()
                message = f"Unknown key {name(item_key)} in {_article(word)}{hint}"
                self.problem(UNKNOWN_KEY, message, key + (item_key,), key_node, anchor=KEY, fix=fix)


def _merge_into(first: dict, later: dict) -> None:
    """mas_execution_manager's merge of a state described again: what the later gives replaces,
    transitions and arguments one by one."""
    for key, value in later.items():
        if key in ("transitions", "arguments") and isinstance(first.get(key), dict) and isinstance(value, dict):
            first[key].update(value)
        else:
            first[key] = value


def _is_null(node) -> bool:
    return isinstance(node, ScalarNode) and node.tag == _NULL


def _kind(node) -> str:
    if isinstance(node, SequenceNode):
        return "a list"
    if isinstance(node, MappingNode):
        return "a mapping"
    if node.tag == _NULL:
        return "null (nothing)"
    if node.tag == _STR:
        return f"the string {name(node.value)}" if len(node.value) <= 40 else "a string"
    return f"the value `{node.value}`" if len(node.value) <= 40 else "a scalar"


def _article(word: str) -> str:
    return f"an {word}" if word[0] in "aeiou" else f"a {word}"


def _quote_hint(node) -> str:
    """YAML 1.1 reads `no`, `on`, `1` as a boolean or number: say how to keep it a name."""
    if isinstance(node, ScalarNode) and node.tag != _NULL and node.value and not node.style:
        return f" (YAML reads `{node.value}` as {'a boolean' if node.tag.endswith('bool') else 'a number'}; quote it: `'{node.value}'`)"
    return ""
