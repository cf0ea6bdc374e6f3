"""Which known name a misspelt one probably meant ("did you mean"), at any number of names.

The answer is difflib's closest match: similarity ratio at least 0.6, ties to the
larger name, as ``difflib.get_close_matches(word, names, n=1)``. Comparing a word with
every name is quadratic over a file with many findings, so a :class:`Suggester` is
built once per list of names and compares each word with a bounded few:

- every name of a similar length, when there are at most ``_EXACT`` of them (the
  answer is then exactly difflib's);
- otherwise the names one edit away (a character too many, missing, changed, or two
  swapped: `STEP_0123` for `STEP_00123`), found in sorted views of the names by
  their beginning and end; and when there are none, the names next to the word in
  sorted order and in sorted order of the reversed names, which share its longest
  beginning or end, and the names it starts or ends with or holds but for a character
  or two at both ends (`S50001` for `S50001_TYPO`, `S5` for `xS5y`).

Among more than a hundred names of one length, a name with other differences at both
ends (two edits or more) can then be missed: rarely what was meant.

Names are also compared by their words (split at `_`, `.`, `-` and other signs, and at
camelCase humps): for a word of two or more words, the names that share one of its words
(through an index of the words that are in few names; among more than ``_INDEXED`` names,
those that begin with its first word or end with its last) compete with difflib's match, and the name that
shares the most words wins (a word counts when it is equal, or, from four letters, at
least 0.8 similar: `TABEL` for `TABLE`). A name that shares at least half of the words
qualifies even below the ratio cutoff. Ties go to the name that shares the most words
with the ``context`` (for a transition target, the state the transition leaves: a
mistake in `FIND_COLLECTION_ZONE` more probably meant `PERCEIVE_COLLECTION_ZONE` than
`PERCEIVE_INSIDE_BIN`), then to the higher ratio.
"""

from __future__ import annotations

import re
from bisect import bisect_left

from smdl.rules.diagnostics import name

_CUTOFF = 0.6
_EXACT = 100  # names of a similar length compared one by one with the word
_LONGEST = 120  # longer words get no suggestion: no one misspells a name that long by hand
_NEIGHBOURS = 6  # names taken on each side of the word in each sorted order
_SCAN = 128  # names of one length, beginning and end looked at, at most
_LAST = "\U0010ffff"
_COMMON = 50  # a word in more names than this does not bring candidates (`STEP` in `STEP_00001` ...)
_WORD_CUTOFF = 0.8  # two words of four letters or more that are this similar count as one
_INDEXED = 5_000  # up to this many names, every name's words are indexed
_HEAD = re.compile(r"[^\W_]+[\W_]")  # the first word with the sign after it
_TAIL = re.compile(r"[\W_][^\W_]+$")  # the last word with the sign before it
_PARTS = re.compile(r"[^\W_]+")  # letters and digits between signs and underscores
_HUMPS = re.compile(r"[A-Z0-9]+(?![a-z])|[A-Z0-9]?[a-z0-9]+")  # `goToTable`, `GO_TO_A17`, `HTTPServer`


class Suggester:
    """The closest of ``names`` to a word, for many words (build once, ask often)."""

    def __init__(self, names):
        self.names = list(dict.fromkeys(n for n in names if isinstance(n, str)))
        self._lengths: dict[int, list[str]] = {}
        for item in self.names:
            self._lengths.setdefault(len(item), []).append(item)
        self._index: _Index | None = None
        self._by_word: dict[str, list[str]] | None = None

    def _pool(self, word) -> list:
        """The names :meth:`best` compares ``word`` with: all those of a near length when they are
        few, else the ones the index finds likely."""
        window = self._window(len(word))
        if sum(len(bucket) for bucket in window) <= _EXACT:
            return [item for bucket in window for item in bucket]
        if self._index is None:
            self._index = _Index(self.names, self._lengths)
        return self._index.likely(word)

    def best(self, word, context=None):
        """The name ``word`` most probably meant, or None when none is close enough.

        ``context`` is a name near the mistake (the state a misspelt transition leaves):
        between names that share as many words with ``word``, the one that shares more
        words with it wins.
        """
        if not isinstance(word, str) or not self.names or len(word) > _LONGEST:
            return None
        pool = self._pool(word)
        found = _closest(word, pool)
        typed = words(word)
        if len(typed) < 2:
            return found
        return self._by_words(word, typed, found, context)

    def _by_words(self, word, typed, found, context):
        """The name that shares the most words with ``word`` (``found``: difflib's match, or None)."""
        candidates = dict.fromkeys(self._sharing(word, typed))
        if found is not None:
            candidates[found] = None
        if not candidates or (len(candidates) == 1 and found is not None):
            return found
        near = words(context) if isinstance(context, str) else []
        import difflib  # only when a name is misspelt

        matcher = difflib.SequenceMatcher()
        matcher.set_seq2(word)
        best, best_key = None, None
        for item in candidates:
            theirs = words(item)
            common = shared(typed, theirs)
            matcher.set_seq1(item)
            ratio = matcher.ratio()
            if item != found and 2 * common < len(typed) and ratio < _CUTOFF:
                continue
            key = (common, shared(theirs, near) if near else 0, ratio, item)
            if best_key is None or key > best_key:
                best, best_key = item, key
        return best

    def _sharing(self, word, typed):
        """Names that share a word with ``word``: from an index of every name's words, or
        among many names (the index would cost more than the search), the few that begin
        with its first word or end with its last one, found in the sorted views."""
        if len(self.names) <= _INDEXED:
            if self._by_word is None:
                index: dict[str, list[str]] = {}
                for item in self.names:
                    for part in dict.fromkeys(words(item)):
                        index.setdefault(part, []).append(item)
                self._by_word = {part: items for part, items in index.items() if len(items) <= _COMMON}
            return [item for part in typed for item in self._by_word.get(part, ())]
        head, tail = _HEAD.match(word), _TAIL.search(word)
        if head is None or tail is None:
            return []
        if self._index is None:
            self._index = _Index(self.names, self._lengths)
        found = _starting(self._index.forward, head.group())
        found += [item[::-1] for item in _starting(self._index.backward, tail.group()[::-1])]
        return found

    def alone(self, word, match) -> bool:
        """Whether ``match`` is the only name within the did-you-mean bound of ``word``: the one
        name, among those :meth:`best` compares ``word`` with, whose similarity ratio reaches
        the cutoff (a fix that picks it is then safe)."""
        if not isinstance(word, str) or not isinstance(match, str) or len(word) > _LONGEST:
            return False
        pool = self._pool(word)
        import difflib  # only when a name is misspelt

        matcher = difflib.SequenceMatcher()
        matcher.set_seq2(word)
        close = []
        for item in dict.fromkeys([*pool, match]):
            matcher.set_seq1(item)
            if matcher.real_quick_ratio() >= _CUTOFF and matcher.quick_ratio() >= _CUTOFF and matcher.ratio() >= _CUTOFF:
                close.append(item)
                if len(close) > 1:
                    return False
        return close == [match]

    def hint(self, word, what: str = "", context=None) -> str:
        """``"; did you mean `X`?"`` for the closest name, or ``""`` when none is close."""
        match = self.best(word, context)
        if match is None:
            return ""
        return f"; did you mean the {what} {name(match)}?" if what else f"; did you mean {name(match)}?"

    def _window(self, length: int) -> list:
        # A ratio of 0.6 needs the shorter name to be at least 3/7 of the longer one.
        low, high = (length * 3 + 6) // 7, (length * 7) // 3
        return [self._lengths[n] for n in range(low, high + 1) if n in self._lengths]


class _Index:
    """Sorted views of many names, to find the few a word is likely to mean."""

    def __init__(self, names, lengths):
        self.known = frozenset(names)
        self.forward = sorted(names)
        self.backward = sorted(item[::-1] for item in names)
        self.by_length = {n: (sorted(group), sorted(item[::-1] for item in group)) for n, group in lengths.items()}

    def likely(self, word) -> list:
        """Names one edit away from ``word``; when there are none, its sorted neighbours."""
        found = self._one_edit(word)
        if not found:
            # names the word starts or ends with (`S7001` for `S7001_TYPO`: in sorted order
            # `S70010` ... `S70019` come between them), then its neighbours both ways
            known = self.known
            found.update(part for part in (word[:k] for k in range(1, len(word))) if part in known)
            found.update(part for part in (word[k:] for k in range(1, len(word))) if part in known)
            size = len(word)  # and names inside it, a character or two off at both ends
            found.update(part for part in (word[i:j] for i in (1, 2) for j in (size - 2, size - 1)) if part in known)
            found.update(_around(self.forward, word))
            found.update(item[::-1] for item in _around(self.backward, word[::-1]))
        return sorted(found)

    def _one_edit(self, word) -> set:
        size = len(word)
        variants = [word[:i] + word[i + 1 :] for i in range(size)]  # one character too many
        variants += [word[:i] + word[i + 1] + word[i] + word[i + 2 :] for i in range(size - 1)]  # two swapped
        found = {v for v in variants if v in self.known}
        self._shaped(found, word, size, 1)  # one character changed
        self._shaped(found, word, size + 1, 0)  # one character missing
        return found

    def _shaped(self, found, word, length, skip):
        """Add the names of ``length`` that start with ``word[:cut]`` and end with ``word[cut + skip:]``.

        For each cut, the smaller of the two groups is looked at, when it is small enough.
        """
        views = self.by_length.get(length)
        if views is None:
            return
        forward, backward = views
        heads = _prefix_ranges(forward, word)
        tails = _prefix_ranges(backward, word[::-1])
        size = len(word)
        for cut in range(min(len(heads), size - skip + 1)):
            back = size - cut - skip  # length of the tail
            if back >= len(tails):
                continue
            first, last = heads[cut]
            rfirst, rlast = tails[back]
            if last - first <= rlast - rfirst:
                if last - first <= _SCAN:
                    tail = word[cut + skip :]
                    found.update(item for item in forward[first:last] if item.endswith(tail))
            elif rlast - rfirst <= _SCAN:
                head = word[:cut][::-1]
                found.update(item[::-1] for item in backward[rfirst:rlast] if item.endswith(head))


def words(text) -> list:
    """The words of a name, lower case: `PERCEIVE_TABLE`, `goToTable`, `mdr_x.states` -> their parts."""
    found: list[str] = []
    for part in _PARTS.findall(text):
        found.extend(_HUMPS.findall(part) if part.isascii() else (part,))
    return [part.lower() for part in found]


def shared(mine, theirs) -> int:
    """How many of the words ``mine`` have an equal or, from four letters, a near one in ``theirs``."""
    import difflib  # only when a name is misspelt

    pool = list(theirs)
    count = 0
    for part in mine:
        if part in pool:
            pool.remove(part)
            count += 1
            continue
        if len(part) < 4:
            continue
        for other in pool:
            if len(other) >= 4 and difflib.SequenceMatcher(None, part, other).ratio() >= _WORD_CUTOFF:
                pool.remove(other)
                count += 1
                break
    return count


def _prefix_ranges(ordered, word) -> list:
    """``ranges[k]``: where the items starting with ``word[:k]`` are, for every k that has some."""
    first, last = 0, len(ordered)
    ranges = [(first, last)]
    for k in range(1, len(word) + 1):
        prefix = word[:k]
        first = bisect_left(ordered, prefix, first, last)
        last = bisect_left(ordered, prefix + _LAST, first, last)
        if first == last:
            break
        ranges.append((first, last))
    return ranges


def _starting(ordered, prefix) -> list:
    """The items of ``ordered`` that start with ``prefix``, when there are at most ``_COMMON``."""
    first = bisect_left(ordered, prefix)
    last = bisect_left(ordered, prefix + _LAST, first)
    return ordered[first:last] if last - first <= _COMMON else []


def _around(ordered, word) -> list:
    at = bisect_left(ordered, word)
    return ordered[max(0, at - _NEIGHBOURS) : at + _NEIGHBOURS]


def _closest(word, pool):
    """difflib's best match of ``word`` in ``pool``: highest ratio >= the cutoff, ties to the larger name.

    Candidates are tried best bound first and the search stops when no bound can beat
    the best ratio found, so difflib's ratio is computed for a few of them only.
    """
    size = len(word)
    ranked = sorted(((_bound(size, item, word), item) for item in pool), reverse=True)
    import difflib  # only when a name is misspelt: a clean spec never pays for it

    matcher = difflib.SequenceMatcher()
    matcher.set_seq2(word)
    best_score, best = _CUTOFF, None
    for bound, item in ranked:
        if bound < best_score:
            break
        if best is not None and bound == best_score and item < best:
            continue  # could only tie, and a tie goes to the larger name
        matcher.set_seq1(item)
        if matcher.quick_ratio() < best_score:
            continue
        score = matcher.ratio()
        if score > best_score or (score == best_score and (best is None or item > best)):
            best_score, best = score, item
    return best


def _bound(size, item, word) -> float:
    """An upper bound of difflib's ratio: matches are a common subsequence, so at most the
    shorter length, and one less than the length when two different names are as long."""
    other = len(item)
    if other == size:
        matches = size if item == word else size - 1
    else:
        matches = min(size, other)
    total = size + other
    return 2.0 * matches / total if total else 1.0


def closest(word, candidates):
    """The candidate ``word`` most probably meant, or None (what :func:`did_you_mean` names)."""
    return Suggester(candidates).best(word)


def did_you_mean(word, candidates, what: str = "") -> str:
    """``"; did you mean `X`?"`` for the closest candidate, or ``""`` when none is close.

    For one word; a check with many findings builds one :class:`Suggester` and asks it
    for each, so the names are indexed once.
    """
    return Suggester(candidates).hint(word, what)
