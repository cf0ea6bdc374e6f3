"""The doc-test harness itself: it finds the blocks, and a drifted example makes it fail."""

from __future__ import annotations

import textwrap

import pytest
from conftest import ROOT
from docs_support import recipes
from docs_support.blocks import read_blocks
from docs_support.normalise import matches, normalise
from docs_support.session import PageSession, copy_project
from docs_support.shell import console_commands, without_install_steps


def page(tmp_path, text: str, name: str = "page.md"):
    (tmp_path / name).write_text(textwrap.dedent(text), encoding="utf-8")
    return read_blocks(tmp_path / name, tmp_path)


# --- reading blocks ------------------------------------------------------------------------------


def test_blocks_languages_lines_and_content(tmp_path):
    blocks = page(
        tmp_path,
        """\
        Text with ```inline``` code and `` ```mermaid `` in a sentence.

        ```console
        $ echo hi
        hi
        ```

           ~~~~ Python extra words
           x = 1
             y = 2
           ~~~~

        ````markdown
        ```sh
        not a block of its own
        ```
        ````
        ```
        untagged
        """,
    )
    assert [(b.line, b.language) for b in blocks] == [(3, "console"), (8, "python"), (13, "markdown"), (18, "")]
    assert blocks[0].text == "$ echo hi\nhi\n"
    assert blocks[1].text == "x = 1\n  y = 2\n"
    assert "not a block of its own" in blocks[2].text
    assert blocks[3].text == "untagged\n"  # unclosed: runs to the end of the file
    assert blocks[0].id == "page.md:3"


def test_directives_above_a_block(tmp_path):
    blocks = page(
        tmp_path,
        """\
        <!-- doc-test: skip needs a robot -->

        <!-- doc-test: file specs/a.toml -->
        ```toml
        a = 1
        ```
        ```text
        b
        ```
        """,
    )
    first, second = blocks
    assert [(d.name, d.argument) for d in first.directives] == [("skip", "needs a robot"), ("file", "specs/a.toml")]
    assert first.problems == () and second.directives == ()


@pytest.mark.parametrize(
    ("comment", "problem"),
    [
        ("<!-- doc-test: skip -->", "`skip` needs a reason"),
        ("<!-- doc-test: skipp because -->", "unknown doc-test directive `skipp`"),
        ("<!-- doc-test: output please -->", "`output` takes no argument"),
        ("Some prose. <!-- doc-test: skip reason -->", "must be a whole line of its own"),
    ],
)
def test_malformed_directives_are_problems(tmp_path, comment, problem):
    (block,) = page(tmp_path, f"{comment}\n```sh\necho hi\n```\n")
    assert len(block.problems) == 1 and problem in block.problems[0]


# --- commands ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("command", "kept", "dropped"),
    [
        ("pip install .", "", ("pip install .",)),
        ("python -m pip install -q -e '.[test]'", "", ("python -m pip install -q -e '.[test]'",)),
        (
            "python3 -m venv .venv && . .venv/bin/activate && pip install -q . && smdl validate x.toml",
            "smdl validate x.toml",
            ("python3 -m venv .venv", ". .venv/bin/activate", "pip install -q ."),
        ),
        ("sudo apt-get install graphviz && dot -V", "dot -V", ("sudo apt-get install graphviz",)),
        ("smdl validate pip.toml", "smdl validate pip.toml", ()),
        ("pipx run smdl", "pipx run smdl", ()),  # not pip: runs
        ("python -m smdl validate x.toml", "python -m smdl validate x.toml", ()),
    ],
)
def test_install_steps_are_left_out(command, kept, dropped):
    assert without_install_steps(command) == (kept, dropped)


def test_console_commands_with_output_and_continuations():
    commands = console_commands("$ echo a \\\n> b\na b\n$ true\n$ printf 'x\\n'\nx\n", 10)
    assert [(c.text, c.shown, c.line) for c in commands] == [
        ("echo a \\\nb", "a b", 10),
        ("true", "", 13),
        ("printf 'x\\n'", "x", 14),
    ]


def test_console_output_before_a_prompt_is_an_error():
    with pytest.raises(ValueError, match="line 5: output before the first"):
        console_commands("stray\n$ true\n", 5)


# --- comparing output ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("expected", "actual", "same"),
    [
        ("a\nb", "a\nb\n\n", True),
        ("a\nb", "a\nc", False),
        ("a\n...\nd", "a\nb\nc\nd", True),
        ("a\n...\nd", "a\nd", True),
        ("a\n...\nd", "a\nb\nc", False),
        ("took 1.405s", "took 0.2s", True),
        ("took 1.405s", "took 1.405 s", False),
        ('run 0123456789abcdef0123456789abcdef "stamp": 1.5', 'run ffffffffffffffffffffffffffffffff "stamp": 17e9', True),
        ("a  ", "a", True),
        ("a", "A", False),
    ],
)
def test_normalised_comparison(expected, actual, same):
    assert matches(normalise(expected), normalise(actual)) is same


def test_sandbox_path_is_written_project():
    assert normalise("/tmp/x/project/a.toml: ok", "/tmp/x/project") == ["<project>/a.toml: ok"]


# --- whole pages: what passes, and every way a drifted example fails -------------------------


SPEC = """\
sm_id = "m"
states = ["A"]
outcomes = ["DONE"]
[state_descriptions.A]
state_module_name = "m"
state_class_name = "A"
initial_state = true
transitions = { done = "DONE" }
"""


def verdicts(tmp_path, markdown: str) -> list[tuple[str, str]]:
    root = tmp_path / "root"
    root.mkdir()
    (root / "spec.toml").write_text(SPEC, encoding="utf-8")
    blocks = page(root, markdown)
    work = tmp_path / "work"
    work.mkdir()
    (work / "scratch").mkdir()
    session = PageSession(blocks, root, copy_project(root, work), work / "scratch")
    try:
        return [(v.status, v.message) for v in (session.verdict(i) for i in range(len(blocks)))]
    finally:
        session.close()


def statuses(tmp_path, markdown: str) -> list[str]:
    return [status for status, _ in verdicts(tmp_path, markdown)]


def test_a_page_that_tells_the_truth_passes(tmp_path):
    markdown = f"""\
```console
$ smdl validate spec.toml
All checks passed: 1 file checked
$ python3 -m venv .venv && . .venv/bin/activate && pip install . && echo done
done
```

<!-- doc-test: file specs/b.toml -->
```toml
{SPEC}```

```sh
smdl validate specs/b.toml > report.txt 2>&1
test -s report.txt || echo the report is empty
```

```python
import pathlib
count = len(pathlib.Path("report.txt").read_text().splitlines())
```

```python
print(count, "line")
```

<!-- doc-test: output -->
```text
1 line
```

<!-- doc-test: spec -->
```toml
{SPEC}```

<!-- doc-test: excerpt spec.toml -->
```toml
[state_descriptions.A]
state_module_name = "m"
```

<!-- doc-test: skip needs a robot -->
```sh
robot --go
```
"""
    results = verdicts(tmp_path, markdown)
    assert [s for s, _ in results] == ["pass"] * 8 + ["skip"], results
    assert "install steps not run" in results[0][1]


@pytest.mark.parametrize(
    "markdown",
    [
        pytest.param("```console\n$ smdl validate spec.toml\nAll checks passed: 2 files checked\n```\n", id="console-drift"),
        pytest.param("```console\n$ smdl validate missing.toml\n```\n", id="console-unshown-error"),
        pytest.param("```sh\nsmdl validate missing.toml\n```\n", id="sh-command-fails"),
        pytest.param("```sh\nsmdl validate spec.toml\n```\n", id="sh-prints-unshown"),
        pytest.param("```python\nprint('ERROR')\n```\n", id="python-prints-unshown"),
        pytest.param("```python\nraise SystemExit(3)\n```\n", id="python-raises"),
        pytest.param("```python\nprint(1)\n```\n<!-- doc-test: output -->\n```text\n2\n```\n", id="python-output-drift"),
        pytest.param('<!-- doc-test: spec -->\n```toml\nsm_id = "m"\nstates = ["A", "B"]\n```\n', id="spec-invalid"),
        pytest.param("<!-- doc-test: fragment -->\n```toml\na = \n```\n", id="fragment-not-toml"),
        pytest.param("<!-- doc-test: excerpt spec.toml -->\n```toml\nsm_id = \"x\"\n```\n", id="excerpt-drift"),
        pytest.param("```toml\na = 1\n```\n", id="toml-unmarked"),
        pytest.param("```\nsmdl validate\n```\n", id="untagged"),
        pytest.param("```pycon\n>>> 1\n```\n", id="unknown-language"),
        pytest.param('```json\n{"a": }\n```\n', id="json-invalid"),
        pytest.param("```yaml\na: [\n```\n", id="yaml-invalid"),
        pytest.param("<!-- doc-test: output -->\n```text\nx\n```\n", id="output-without-command"),
    ],
)
def test_a_drifted_example_fails(tmp_path, markdown):
    assert statuses(tmp_path, markdown)[-1] == "fail"


def test_a_block_sees_what_earlier_blocks_of_its_page_left(tmp_path):
    markdown = "```python\nvalue = 41\n```\n\n```python\nassert value + 1 == 42\n```\n"
    assert statuses(tmp_path, markdown) == ["pass", "pass"]


def test_asking_for_a_later_block_runs_the_earlier_ones_first(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    blocks = page(root, "```sh\ntouch made.txt\n```\n\n```sh\ntest -f made.txt\n```\n")
    (tmp_path / "scratch").mkdir()
    session = PageSession(blocks, root, copy_project(root, tmp_path), tmp_path / "scratch")
    try:
        assert session.verdict(1).status == "pass"
    finally:
        session.close()


# --- CI recipes ----------------------------------------------------------------------------------


def workflow(*runs: str) -> dict:
    return {"jobs": {"j": {"steps": [{"uses": "actions/checkout@v4"}, *({"run": r} for r in runs)]}}}


def test_a_workflow_that_works_passes(tmp_path):
    steps = workflow(
        'pip install "smdl-robot @ git+<repository URL>@<commit SHA>"',
        "smdl render diagram specs/pick_and_place.toml -o docs/p.mmd --check",
        "smdl validate --format sarif --exit-zero specs/ > out.sarif",
    )
    steps["jobs"]["j"]["steps"].append({"uses": "github/codeql-action/upload-sarif@v3", "with": {"sarif_file": "out.sarif"}})
    assert recipes.run_workflow(steps, ROOT, tmp_path) == []


@pytest.mark.parametrize(
    "run",
    [
        "smdl validate --no-such-option specs/",
        "smdl render diagram specs/missing.toml -o docs/p.mmd --check",
        "smdl validate --format sarif specs/ > out.sarif\nfalse",
    ],
)
def test_a_workflow_step_the_cli_rejects_fails(tmp_path, run):
    problems = recipes.run_workflow(workflow(run), ROOT, tmp_path)
    assert len(problems) == 1 and "exited" in problems[0]


def test_a_sarif_upload_of_a_file_never_written_fails(tmp_path):
    steps = workflow("smdl validate specs/")
    steps["jobs"]["j"]["steps"].append({"uses": "github/codeql-action/upload-sarif@v3", "with": {"sarif_file": "x.sarif"}})
    (problem,) = recipes.run_workflow(steps, ROOT, tmp_path)
    assert "was not written" in problem


@pytest.mark.parametrize(
    ("repo", "problem"),
    [
        ({"repo": "<repository URL>", "rev": "v0.1.0", "hooks": [{"id": "smdl-validate"}]}, "neither a commit SHA"),
        ({"repo": "<repository URL>", "rev": "<commit SHA>", "hooks": [{"id": "smdl-lint"}]}, "not in .pre-commit-hooks"),
        (
            {"repo": "local", "hooks": [{"id": "d", "name": "d", "language": "system", "entry": "smdl render diagram x.toml"}]},
            "failed",
        ),
        (
            {
                "repo": "local",
                "hooks": [
                    {
                        "id": "d",
                        "name": "d",
                        "language": "system",
                        "files": "^specs/other\\.toml$",
                        "entry": "smdl render diagram specs/pick_and_place.toml -o d/p.mmd --check",
                    }
                ],
            },
            "does not match the spec it names",
        ),
        ({"repo": "local", "hooks": [{"id": "d", "entry": "true"}]}, "lacks language, name"),
    ],
)
def test_a_pre_commit_config_that_would_not_work_fails(tmp_path, repo, problem):
    problems = recipes.check_pre_commit_config({"repos": [repo]}, ROOT, tmp_path)
    assert len(problems) == 1 and problem in problems[0], problems


def test_a_pre_commit_config_that_works_passes(tmp_path):
    config = {
        "repos": [
            {"repo": "<repository URL>", "rev": "0" * 40, "hooks": [{"id": "smdl-validate"}]},
            {
                "repo": "local",
                "hooks": [
                    {
                        "id": "d",
                        "name": "d",
                        "language": "system",
                        "files": "^specs/pick_and_place\\.toml$",
                        "entry": "smdl render diagram specs/pick_and_place.toml -o d/p.mmd --check",
                    }
                ],
            },
        ]
    }
    assert recipes.check_pre_commit_config(config, ROOT, tmp_path) == []
