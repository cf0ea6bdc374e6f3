"""Every exit code smdl's commands use, in one place.

The generated executor embeds the runtime driver, which reads these names too (the
executor's generator copies this module's assignments in by AST).
"""

OK = 0  # clean: no findings, no drift, the run ended with a success outcome
FINDINGS = 1  # validate found problems; --check found drift; a run ended with another outcome
USAGE = 2  # bad options, a file that cannot be read or written, a spec with errors
RUN_ERROR = 3  # a run could not start or a state failed (import, construction, exception)
INTERRUPTED = 130  # the run was stopped by Ctrl-C / preemption (128 + SIGINT)
