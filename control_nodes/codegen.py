"""Compile CasADi functions to a shared library once, cache it, and load it.

The C source CasADi generates is deterministic for a given model, weights and horizon, so its
hash is the cache key: a library built once is reused by every later start, test and CI job.
Where no C compiler is found (or it fails) the interpreted functions are used, with a warning.
"""
from __future__ import annotations

import hashlib
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

from interfaces.paths import cache_dir

CACHE_DIR = cache_dir("codegen")
CFLAGS = ["-O2", "-fPIC", "-shared", "-march=x86-64", "-fno-math-errno"]


def _source(functions, name: str) -> str:
    import casadi as ca

    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    return gen.dump()


def compile_functions(functions: list, name: str, cache_dir: Path = CACHE_DIR,
                      compiler: str = "gcc") -> tuple[dict, str]:
    """Returns ({function name: callable Function}, how) with how in {"cached", "compiled",
    "interpreted"}."""
    import casadi as ca

    interpreted = {f.name(): f for f in functions}
    cc = shutil.which(compiler)
    if cc is None:
        warnings.warn(f"no C compiler '{compiler}' found: the MPC runs interpreted (slower)",
                      stacklevel=2)
        return interpreted, "interpreted"
    source = _source(functions, name)
    key = hashlib.sha256((source + " ".join(CFLAGS) + ca.__version__).encode()).hexdigest()[:16]
    library = Path(cache_dir) / f"{name}_{key}.so"
    how = "cached"
    if not library.is_file():
        how = "compiled"
        library.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory() as tmp:
            c_file = Path(tmp) / f"{name}.c"
            c_file.write_text(source)
            out = Path(tmp) / library.name
            result = subprocess.run([cc, *CFLAGS, "-o", str(out), str(c_file), "-lm"],
                                    capture_output=True, text=True)
            if result.returncode != 0:
                warnings.warn(f"compiling {name} failed ({result.stderr.strip()[:200]}): "
                              "the MPC runs interpreted (slower)", stacklevel=2)
                return interpreted, "interpreted"
            shutil.move(str(out), library)  # atomic within one file system, else a copy
    return {n: ca.external(n, str(library)) for n in interpreted}, how
