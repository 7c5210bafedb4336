"""The C extension of pkm-kinematics; everything else is declared in pyproject.toml.

``pkm.core._native`` (pkm/core/_native.c, the compiled lanes of pkm/core/native.py) is
optional: without a C compiler the install goes on without it and the Python path runs.
The sha256 of the C source is compiled in (the macro PKM_NATIVE_SOURCE_SHA256, the
module's ``SOURCE_SHA256``): in a checkout, pkm.core.native does not use a module built
from another version of the source (an editable install after ``_native.c`` was edited).
"""

import hashlib
from pathlib import Path

from setuptools import Extension, setup

SOURCE = "pkm/core/_native.c"  # relative to this file (setuptools wants relative sources)
DIGEST = hashlib.sha256((Path(__file__).resolve().parent / SOURCE).read_bytes()).hexdigest()

setup(
    ext_modules=[
        Extension(
            "pkm.core._native",
            sources=[SOURCE],
            define_macros=[("PKM_NATIVE_SOURCE_SHA256", f'"{DIGEST}"')],
            extra_compile_args=["-O2"],
            optional=True,
        )
    ]
)
