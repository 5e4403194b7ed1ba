"""C code generation of a CasADi Function, compiled with the system compiler and cached.

``compiled(fn)`` writes ``fn`` (and everything it calls, QP solver included) to C, compiles it
with ``$CC`` (default ``cc``) into a shared library under ``$XDG_CACHE_HOME/tractor_trailer_nmpc``
(``~/.cache/...`` by default, never the source tree) and loads it with ``casadi.external``. The
file name carries a hash of the generated source, the CasADi version and the flags, so a changed
problem compiles once and an unchanged one loads at once. Without a compiler, or when compiling
fails, the original Function is returned with the reason: the caller falls back to CasADi's
virtual machine.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

FLAGS = ("-O2", "-fPIC", "-shared")


def cache_dir() -> Path:
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "tractor_trailer_nmpc"


def compiled(fn: ca.Function, timeout_s: float = 600.0) -> tuple[ca.Function, str]:
    """``(function, note)``: the compiled ``fn`` if possible, else ``fn`` itself; ``note`` says which."""
    compiler = shutil.which(os.environ.get("CC", "cc"))
    if compiler is None:
        return fn, "codegen: no C compiler found, using the CasADi virtual machine"
    with tempfile.TemporaryDirectory(prefix="tt_codegen_") as tmp:
        source = Path(tmp) / f"{fn.name()}.c"
        gen = ca.CodeGenerator(source.name, {"with_header": False})
        gen.add(fn)
        gen.generate(tmp + os.sep)
        text = source.read_bytes()
        key = hashlib.sha256(text + ca.__version__.encode() + " ".join(FLAGS).encode()).hexdigest()[:16]
        target = cache_dir() / f"{fn.name()}_{key}.so"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            partial = target.with_name(f"{target.name}.{os.getpid()}.partial")   # same directory: atomic rename
            try:
                subprocess.run([compiler, *FLAGS, str(source), "-o", str(partial), "-lm"], check=True,
                               capture_output=True, timeout=timeout_s)
            except (subprocess.SubprocessError, OSError) as exc:
                partial.unlink(missing_ok=True)
                detail = getattr(exc, "stderr", b"") or b""
                return fn, f"codegen: compiling failed ({type(exc).__name__}: {detail[-200:].decode(errors='replace')}), " \
                           "using the CasADi virtual machine"
            os.replace(partial, target)
            note = f"codegen: compiled {target}"
        else:
            note = f"codegen: loaded {target} (cached)"
    try:
        return ca.external(fn.name(), str(target)), note
    except RuntimeError as exc:
        return fn, f"codegen: loading {target} failed ({exc}), using the CasADi virtual machine"
