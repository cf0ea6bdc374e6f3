"""The real-editor smoke test of `smdl lsp`: a headless Neovim session runs the server.

Neovim's built-in client (Debian's `neovim`; skipped where it is not installed) opens a spec
with a typo, receives the server's SM101 at the typo's columns, and asks for the definition
of a `states` entry, which is that state's table. The Lua uses only what Neovim 0.7 (Debian
12) already has, so the set-up of docs/editors.md is tried with the oldest client it names.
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
NVIM = shutil.which("nvim")

SMOKE = """
local id = vim.lsp.start_client({ name = "smdl", cmd = { vim.env.SMDL_PYTHON, "-m", "smdl", "lsp" }, root_dir = vim.fn.getcwd() })
vim.lsp.buf_attach_client(0, id)
local ok = vim.wait(120000, function() return #vim.diagnostic.get(0) > 0 end, 50)
local found = {}
for _, d in ipairs(vim.diagnostic.get(0)) do
  table.insert(found, { code = d.code, lnum = d.lnum, col = d.col, end_col = d.end_col, source = d.source })
end
local params = vim.lsp.util.make_position_params()
params.position = { line = tonumber(vim.env.SMDL_LINE), character = tonumber(vim.env.SMDL_CHARACTER) }
local answer = vim.lsp.buf_request_sync(0, "textDocument/definition", params, 120000)
local target = vim.NIL
for _, reply in pairs(answer or {}) do
  local result = reply.result
  if result and result.range then target = result.range.start.line end
  if result and result[1] then target = result[1].range.start.line end
end
vim.fn.writefile({ vim.fn.json_encode({ ok = ok, found = found, definition = target }) }, vim.env.SMDL_OUT)
vim.cmd("qa!")
"""


@pytest.mark.skipif(NVIM is None, reason="needs Neovim (apt-get install neovim)")
def test_neovim_receives_the_finding_and_an_answer_to_definition(tmp_path):
    text = (EXAMPLES / "pick_and_place.toml").read_text(encoding="utf-8").replace('succeeded = "PICK"', 'succeeded = "PIKC"', 1)
    lines = text.split("\n")
    (tmp_path / "spec.toml").write_text(text, encoding="utf-8")
    (tmp_path / "smoke.lua").write_text(SMOKE, encoding="utf-8")
    out = tmp_path / "out.json"
    env = {**os.environ, "SMDL_PYTHON": sys.executable, "SMDL_OUT": str(out),
           "SMDL_LINE": "1", "SMDL_CHARACTER": str(lines[1].index('"SCAN_TABLE"') + 2)}
    subprocess.run([NVIM, "--headless", "-u", "NONE", "-i", "NONE", "-c", "edit spec.toml", "-c", "luafile smoke.lua"],
                   cwd=tmp_path, env=env, timeout=300, stdin=subprocess.DEVNULL, capture_output=True)
    answer = json.loads(out.read_text(encoding="utf-8"))
    typo = next(i for i, row in enumerate(lines) if '"PIKC"' in row)
    column = lines[typo].index('"PIKC"')
    assert answer["ok"] is True
    assert answer["found"] == [{"code": "SM101", "lnum": typo, "col": column, "end_col": column + 6, "source": "smdl"}]
    assert lines[answer["definition"]].strip() == "[state_descriptions.SCAN_TABLE]"
