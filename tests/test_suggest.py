"""Did-you-mean: difflib's answer for short lists, the right name among many, bounded work."""

from __future__ import annotations

import difflib
import random

import pytest
from conftest import examples
from hypothesis import given, settings
from hypothesis import strategies as st

from smdl.rules import suggest
from smdl.rules.suggest import Suggester, did_you_mean

words = st.text(alphabet="abAB_1é", max_size=7)


def _difflib(word, names):
    match = difflib.get_close_matches(word, list(dict.fromkeys(names)), n=1, cutoff=0.6)
    return match[0] if match else None


@settings(max_examples=examples(500), deadline=None)
@given(words, st.lists(words, max_size=12))
def test_short_lists_get_difflibs_answer_unless_a_name_shares_more_words(word, names):
    found, expected = Suggester(names).best(word), _difflib(word, names)
    typed = suggest.words(word)
    if len(typed) < 2:
        assert found == expected  # one word: characters only, exactly difflib
        return
    if expected is not None:
        assert found is not None
    if found != expected:
        # a name chosen over difflib's shares more words, or as many and is as similar
        def key(item):
            return suggest.shared(typed, suggest.words(item)), difflib.SequenceMatcher(None, item, word).ratio()

        assert expected is None or key(found) >= key(expected)
        common, ratio = key(found)
        assert ratio >= 0.6 or 2 * common >= len(typed)


@settings(max_examples=examples(300), deadline=None)
@given(words, st.lists(words, min_size=1, max_size=12))
def test_bounded_search_finds_difflibs_best_in_any_pool(word, names):
    # The bound-ordered search must give what comparing with every candidate gives.
    assert suggest._closest(word, list(dict.fromkeys(names))) == _difflib(word, names)


def test_the_best_match_among_100000_names_is_not_cut_away():
    names = [f"S{i}" for i in range(100_000)]
    assert did_you_mean("S50001_TYPO", names) == "; did you mean `S50001`?"
    suggester = Suggester(names)
    assert suggester.best("S9999_TYPO") == "S9999"
    # `S70010` ... `S70019` sort between `S7001` and the word: still found
    assert suggester.best("S7001_TYPO") == "S7001" == _difflib("S7001_TYPO", names)
    assert suggester.best("TYPO_S7001") == "S7001"
    assert suggester.best("xS7001y") == "S7001" == _difflib("xS7001y", names)


def _misspell(word, rng):
    i = rng.randrange(1, len(word) - 1)
    kind = rng.randrange(4)
    if kind == 0:
        return word[:i] + word[i + 1] + word[i] + word[i + 2 :]
    if kind == 1:
        return word[:i] + word[i + 1 :]
    if kind == 2:
        return word[:i] + "X" + word[i + 1 :]
    return word[:i] + "Y" + word[i:]


@pytest.mark.slow  # difflib over many thousand names, as the reference
def test_one_edit_typos_among_many_similar_names_get_difflibs_answer():
    rng = random.Random(11)
    names = [f"STEP_{i:04d}_MOVE" for i in range(3_000)] + [f"GO_TO_{c}{i}" for c in "AB" for i in range(300)]
    suggester = Suggester(names)
    for _ in range(30):
        word = _misspell(rng.choice(names), rng)
        found, expected = suggester.best(word), _difflib(word, names)
        # Equal names or, when difflib has several equally close names, an equally close one.
        ratio = difflib.SequenceMatcher(None, found or "", word).ratio()
        assert found == expected or ratio == difflib.SequenceMatcher(None, expected or "", word).ratio(), word


def test_typos_at_the_start_or_end_among_many_names():
    names = [f"NAV_{i:05d}_GOAL" for i in range(5_000)]
    suggester = Suggester(names)
    assert suggester.best("AV_01234_GOAL") == "NAV_01234_GOAL"
    assert suggester.best("NAV_01234_GOA") == "NAV_01234_GOAL"
    assert suggester.best("NAV_01234_GOALS") == "NAV_01234_GOAL"
    assert suggester.best("NVA_01234_GOAL") == "NAV_01234_GOAL"


def test_candidates_per_word_are_bounded():
    names = [f"S{i}" for i in range(50_000)]
    index = suggest._Index(names, {n: [x for x in names if len(x) == n] for n in {len(x) for x in names}})
    for word in ("S12X45", "S1234_TYPO", "S", "SX"):
        # one-edit names are at most one group per cut and length; neighbours a fixed few
        assert len(index.likely(word)) <= (2 * len(word) + 3) * suggest._SCAN + 4 * suggest._NEIGHBOURS


def test_no_suggestion_for_absurdly_long_words_or_odd_values():
    names = ["x" * 500, "PICK"]
    assert Suggester(names).best("x" * 499) is None
    assert Suggester(names).best(3) is None
    assert Suggester([]).best("PICK") is None
    assert Suggester([1, None, "PICK"]).hint("PIKC", "state") == "; did you mean the state `PICK`?"


def test_a_tie_goes_to_the_larger_name_even_when_it_is_tried_later():
    # `abcaca` has the higher bound and is tried first; `bac` ties it and is the larger name.
    assert _difflib("bacaac", ["abcaca", "bac"]) == "bac"
    assert Suggester(["abcaca", "bac"]).best("bacaac") == "bac"


def test_words_of_names():
    assert suggest.words("PERCEIVE_TABLE") == ["perceive", "table"]
    assert suggest.words("goToTable") == ["go", "to", "table"]
    assert suggest.words("HTTPServer2") == ["http", "server2"]
    assert suggest.words("mdr_x.scenario_states") == ["mdr", "x", "scenario", "states"]
    assert suggest.words("GO_TO_A17") == ["go", "to", "a17"]
    assert suggest.words("étape_été") == ["étape", "été"]
    assert suggest.words("__") == []


def test_shared_words_count_near_words_from_four_letters():
    assert suggest.shared(["scan", "tabel"], ["scan", "table"]) == 2
    assert suggest.shared(["go", "to"], ["og", "to"]) == 1  # short words must be equal
    assert suggest.shared(["dock", "dock"], ["dock"]) == 1  # each word of the name counts once
    assert suggest.shared(["dock", "topic"], ["undock", "topic"]) == 2


# Names of the real take_out_garbage spec (mas_domestic_robotics), where `PERCEIVE_TABLE` is a target
GARBAGE = ["LISTEN", "PROCESS_SPEECH_COMMAND", "ENTER", "GO_TO_BIN", "FIND_BIN", "PERCEIVE_INSIDE_BIN", "PICK_OBJECT",
           "GO_TO_COLLECTION_ZONE", "PLACE_OBJECT", "CHECK_BINS_LEFT", "EXIT", "PICK_GARBAGE_BAG", "FIND_COLLECTION_ZONE",
           "PERCEIVE_COLLECTION_ZONE", "DONE", "TIMEOUT"]


def test_a_tie_on_words_goes_to_the_name_near_the_mistake():
    suggester = Suggester(GARBAGE)
    assert suggester.best("PERCEIVE_TABLE") == "PERCEIVE_INSIDE_BIN"  # no context: characters decide the tie
    assert suggester.best("PERCEIVE_TABLE", "FIND_COLLECTION_ZONE") == "PERCEIVE_COLLECTION_ZONE"
    assert suggester.best("PERCEIVE_TABLE", "PERCEIVE_COLLECTION_ZONE") == "PERCEIVE_COLLECTION_ZONE"
    assert suggester.best("PERCEIVE_TABLE", "GO_TO_BIN") == "PERCEIVE_INSIDE_BIN"
    assert suggester.hint("PERCEIVE_TABLE", "state", "FIND_COLLECTION_ZONE") == "; did you mean the state `PERCEIVE_COLLECTION_ZONE`?"


def test_more_shared_words_beat_a_closer_spelling():
    # `GO_TO_KITE` is closer by characters; `GO_TO_KITCHEN_TABLE` shares three words (`KITCHN` is near `KITCHEN`)
    assert _difflib("GO_TO_KITCHN", ["GO_TO_KITCHEN_TABLE", "GO_TO_KITE"]) == "GO_TO_KITE"
    assert Suggester(["GO_TO_KITCHEN_TABLE", "GO_TO_KITE"]).best("GO_TO_KITCHN") == "GO_TO_KITCHEN_TABLE"
    # half the words shared qualifies below difflib's cutoff; fewer does not
    assert difflib.SequenceMatcher(None, "PERCEIVE_COLLECTION_ZONE", "PERCEIVE_TABLE").ratio() < 0.6
    assert Suggester(["PERCEIVE_COLLECTION_ZONE"]).best("PERCEIVE_TABLE") == "PERCEIVE_COLLECTION_ZONE"
    assert Suggester(["PERCEIVE_COLLECTION_ZONE"]).best("PERCEIVE_THE_TABLE") is None


def test_a_word_in_many_names_brings_no_candidates():
    names = [f"STEP_{i:05d}_MOVE" for i in range(2_000)]
    suggester = Suggester(names)
    assert suggester.best("STEP_01234_MOVX") == "STEP_01234_MOVE"
    assert suggester._by_word is not None and "step" not in suggester._by_word and "move" not in suggester._by_word


def test_among_many_names_words_come_from_the_first_and_last_word():
    # more names than are worth indexing: those that begin with the first word or end with the last compete
    names = [f"GO_{i:05d}" for i in range(suggest._INDEXED + 1)] + GARBAGE + ["GRASP_TABLE"]
    suggester = Suggester(names)
    assert suggester.best("PERCEIVE_TABLE", "FIND_COLLECTION_ZONE") == "PERCEIVE_COLLECTION_ZONE"
    assert suggester.best("LIFT_TABLE") == "GRASP_TABLE"  # the last word, below difflib's cutoff
    assert suggester._by_word is None  # no index of every name's words was built
    assert suggester.best("GO_00042_X") == "GO_00042"  # `GO_` begins too many names: characters decide
