"""Editors running `smdl lsp` (docs/editors.md): Emacs with eglot for real, VS Code's extension as files.

Emacs with eglot: a batch session receives the finding of a typo.

Debian 12's Emacs 28 has eglot from `elpa-eglot` (Emacs 29 has it built in); the test skips
without `emacs` or without eglot. The session opens a spec with a typo in `conf-toml-mode`
(Emacs's mode for `.toml`), starts eglot on the server as docs/editors.md sets it up, and
prints each diagnostic of the first non-empty publication, which must be what
`smdl validate` reports.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest
from conftest import EXAMPLES

pytest.importorskip("pygls")
EMACS = shutil.which("emacs")

SESSION = r"""
(package-initialize)
(unless (require 'eglot nil t) (princ "NO-EGLOT\n") (kill-emacs 4))
(require 'cl-lib)
(defvar smdl-seen nil)
(cl-defmethod eglot-handle-notification :before
  (_server (_method (eql textDocument/publishDiagnostics)) &key uri diagnostics &allow-other-keys)
  (when (and (string-suffix-p "spec.toml" uri) (> (length diagnostics) 0))
    (setq smdl-seen diagnostics)))
(setq eglot-server-programs `((conf-toml-mode . (,(getenv "SMDL_PYTHON") "-m" "smdl" "lsp"))))
(find-file (getenv "SMDL_SPEC"))
(conf-toml-mode)
(eglot '(conf-toml-mode) (cons 'transient default-directory) 'eglot-lsp-server
       (cdr (assq 'conf-toml-mode eglot-server-programs)) "toml")
;; a hung server ends the session (exit 3) instead of the test
(with-timeout (120 (princ "TIMEOUT\n") (kill-emacs 3))
  (while (null smdl-seen) (accept-process-output nil 0.05)))
(cl-loop for d across smdl-seen
         do (let ((start (plist-get (plist-get d :range) :start)) (end (plist-get (plist-get d :range) :end)))
              (princ (format "DIAGNOSTIC %s %s %s %s %s\n" (plist-get d :code) (plist-get start :line)
                             (plist-get start :character) (plist-get end :character) (plist-get d :source)))))
(kill-emacs 0)
"""


@pytest.mark.skipif(EMACS is None, reason="emacs is not installed (Debian: apt-get install emacs-nox elpa-eglot)")
def test_emacs_eglot_receives_the_finding_of_a_typo(tmp_path):
    text = (EXAMPLES / "pick_and_place.toml").read_text(encoding="utf-8").replace('succeeded = "PICK"', 'succeeded = "PIKC"', 1)
    spec = tmp_path / "spec.toml"
    spec.write_text(text, encoding="utf-8")
    (tmp_path / "session.el").write_text(SESSION, encoding="utf-8")
    env = {**os.environ, "SMDL_PYTHON": sys.executable, "SMDL_SPEC": str(spec), "HOME": str(tmp_path)}
    done = subprocess.run([EMACS, "--batch", "-l", str(tmp_path / "session.el")], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=300)
    if done.returncode == 4:
        pytest.skip("eglot is not available to this Emacs (Debian: apt-get install elpa-eglot)")
    assert done.returncode == 0, done.stdout + done.stderr[-3000:]
    got = [line.split()[1:] for line in done.stdout.splitlines() if line.startswith("DIAGNOSTIC ")]
    line = next(i for i, row in enumerate(text.split("\n")) if 'succeeded = "PIKC"' in row)
    column = text.split("\n")[line].index('"PIKC"')
    assert got == [["SM101", str(line), str(column), str(column + len('"PIKC"')), "smdl"]]


VSCODE = EXAMPLES.parent / "editors" / "vscode"


def test_the_vscode_extension_starts_smdl_lsp_for_toml_and_yaml():
    manifest = json.loads((VSCODE / "package.json").read_text(encoding="utf-8"))
    assert (VSCODE / manifest["main"]).is_file()
    assert set(manifest["activationEvents"]) == {"onLanguage:toml", "onLanguage:yaml"}
    assert manifest["contributes"]["configuration"]["properties"]["smdl.command"]["default"] == ["smdl", "lsp"]
    assert "vscode-languageclient" in manifest["dependencies"]
    source = (VSCODE / "extension.js").read_text(encoding="utf-8")
    assert 'get("command", ["smdl", "lsp"])' in source and 'language: "toml"' in source and 'language: "yaml"' in source
    node = shutil.which("node")
    if node is not None:  # the JavaScript parses
        subprocess.run([node, "--check", str(VSCODE / "extension.js")], check=True, timeout=60)
