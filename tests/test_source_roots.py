"""Where a module lives under the source roots: found on demand as the full index of every module gives it."""

from __future__ import annotations

import os
import tempfile

from conftest import examples
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from smdl.source.roots import SourceRoots

_SKIP = {".git", ".hg", ".svn", ".tox", ".nox", ".venv", "venv", "node_modules", "__pycache__", "build", "dist"}


def reference_index(roots) -> dict:
    """The index as it was built before modules were found on demand: every module under an os.walk, ranked."""
    index: dict = {}
    for order, top in enumerate(roots):
        packages = set()
        for folder, dirs, files in os.walk(top):
            dirs[:] = sorted(d for d in dirs if d not in _SKIP and not d.startswith("."))
            rel = os.path.relpath(folder, top)
            parts = () if rel == "." else tuple(rel.split(os.sep))
            if "__init__.py" in files:
                packages.add(parts)
            first = len(parts)
            while first > 0 and parts[first - 1].isidentifier():
                first -= 1
            starts = [(s, os.path.join(top, *parts[:s]) if s else top) for s in range(first, len(parts) + 1)
                      if not (s > 0 and parts[:s] in packages and parts[s - 1] != "src")]
            for filename in sorted(files):
                stem = filename[:-3]
                if not filename.endswith(".py") or not stem.isidentifier():
                    continue
                names = parts if stem == "__init__" else (*parts, stem)
                path = os.path.join(folder, filename)
                for start, root in starts:
                    if names[start:]:
                        name = ".".join(names[start:])
                        index.setdefault(name, []).append((name, path, root, stem == "__init__", (order, start, path)))
    return {name: sorted(found, key=lambda m: m[4]) for name, found in index.items()}


def described(module):
    return None if module is None else (module.name, module.path, module.root, module.package, module.rank)


FOLDERS = ["src", "ros", "pkg", "a", "b", "1bad", "my-pkg", ".hidden", "build"]
FILES = ["__init__.py", "a.py", "pkg.py", "m.py", "src.py", "2.py", "notes.txt"]
trees = st.lists(
    st.tuples(st.lists(st.sampled_from(FOLDERS), max_size=4), st.sampled_from(FILES)), min_size=1, max_size=25,
)


def build(top, tree, link=False):
    for folders, filename in tree:
        folder = os.path.join(top, *folders)
        os.makedirs(folder, exist_ok=True)
        with open(os.path.join(folder, filename), "w", encoding="utf-8") as handle:
            handle.write("X = 1\n")
    if link:
        os.symlink(os.path.join(top, "pkg"), os.path.join(top, "linked"), target_is_directory=True)


@settings(max_examples=examples(200), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees, st.lists(st.sampled_from(FOLDERS[:4]), max_size=2), st.booleans(), st.booleans())
def test_a_module_is_found_as_the_full_index_ranks_it(tree, second, two_roots, link):
    with tempfile.TemporaryDirectory() as folder:
        build(folder, tree, link)
        roots = [folder, os.path.join(folder, *second)] if two_roots else [folder]
        expected = reference_index(roots)
        found = SourceRoots(roots)
        names = [*expected, "a.a.a", "pkg.m.x", "m", "src.pkg.a", "linked.a", "linked.m"]
        for name in names:
            best = expected.get(name)
            assert described(found.find(name)) == (best[0] if best else None), name
        index = SourceRoots(roots).index()
        assert {name: [described(m) for m in candidates] for name, candidates in index.items()} == expected


def test_a_folder_added_after_the_walk_is_noticed(tmp_path):
    (tmp_path / "pkg").mkdir()
    (tmp_path / "pkg" / "__init__.py").write_text("", encoding="utf-8")
    roots = SourceRoots([str(tmp_path)])
    assert roots.find("pkg.states") is None
    assert roots.unchanged()
    (tmp_path / "pkg" / "states.py").write_text("X = 1\n", encoding="utf-8")
    os.utime(tmp_path / "pkg", ns=(1, 1))  # a coarse clock must not hide it
    assert not roots.unchanged()
    assert SourceRoots([str(tmp_path)]).find("pkg.states") is not None
