"""`make mutate`'s second pass: mutmut over the numba-compiled modules, run as plain Python.

Usage: ``python tests/mutate_uncompiled.py run|results|show NAME|...`` (mutmut's own commands).

mutmut cannot mutate the compiled core as it stands, for two reasons:
- it leaves every decorated function alone, and every function of control/osc.py and control/jt_pd.py
  is decorated (``@kernel``, model/jit.py);
- its trampolines are Python that numba cannot compile.
So this pass runs with NUMBA_DISABLE_JIT=1, under which the decorators of model/jit.py return the
function itself, and lets mutmut mutate the functions those decorators alone decorate. Its settings are
``[tool.mutmut]`` overlaid by ``[tool.mutmut.uncompiled]`` in pyproject.toml (other modules, other tests,
its own mutants folder), so the first pass (plain ``mutmut``, compiled) is untouched.
"""

from __future__ import annotations

import os
import sys

os.environ["NUMBA_DISABLE_JIT"] = "1"  # before numba is imported, in this process and every child

import libcst as cst  # noqa: E402  (mutmut's parser)
from mutmut import configuration  # noqa: E402
from mutmut.__main__ import cli  # noqa: E402
from mutmut.mutation.file_mutation import MutationVisitor  # noqa: E402

COMPILE_DECORATORS = frozenset({"kernel", "leaf", "entry"})  # model/jit.py: identities under NUMBA_DISABLE_JIT


def _compiled_only(node: cst.CSTNode) -> bool:
    """A function whose every decorator is one of model/jit.py's."""
    return (isinstance(node, cst.FunctionDef) and bool(node.decorators)
            and all(isinstance(d.decorator, cst.Name) and d.decorator.value in COMPILE_DECORATORS
                    for d in node.decorators))


_skip = MutationVisitor._skip_node_and_children


def _skip_but_compiled(self: MutationVisitor, node: cst.CSTNode) -> bool:
    """mutmut's rule, except that a decorator of model/jit.py does not exempt a function (a pragma still does)."""
    if not _skip(self, node):
        return False
    return not _compiled_only(node) or node.name.value in self.ignored_functions


_reader = configuration._config_reader


def _uncompiled_reader():
    """[tool.mutmut] with the keys of [tool.mutmut.uncompiled] in place of its own."""
    base = _reader()
    overlay = base("uncompiled", None)
    if overlay is None:
        raise SystemExit("pyproject.toml has no [tool.mutmut.uncompiled] table for this pass")
    return lambda key, default: overlay[key] if key in overlay else base(key, default)


MutationVisitor._skip_node_and_children = _skip_but_compiled
configuration._config_reader = _uncompiled_reader
configuration.reset_config()  # importing mutmut.__main__ has read [tool.mutmut] already

if __name__ == "__main__":
    sys.exit(cli())
