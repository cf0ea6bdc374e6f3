"""``smdl lsp``: the language server (the optional extra ``smdl-robot[lsp]``, pygls).

:mod:`smdl.lsp.features` answers from smdl's own pipeline (no pygls), :mod:`smdl.lsp.positions`
converts columns between code points and the client's units, and :mod:`smdl.lsp.server` is the
pygls server; only ``smdl lsp`` imports it.
"""
