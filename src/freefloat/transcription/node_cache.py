"""Compiled node Functions found in the cache without building their SX graphs first.

A solve whose node libraries are cached needs of the SX node Functions
(:mod:`freefloat.transcription.node_builder`) only their sizes and sparsity patterns; building
them took 0.4 s for the 7-joint satellite arm and 2.4 s for the 14-joint dual arm, in every
run. Those patterns are kept in a small file named after the same recipe as the libraries
(:func:`save_pattern`), and :func:`cached_compiled` assembles the compiled
:class:`~freefloat.transcription.node_builder.NodeFunctions` from the two. This lives apart from
the builder so that its code is not part of the builder's recipe (editing it renames nothing).
"""

from __future__ import annotations

import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from freefloat.ocp import Phase
from freefloat.transcription import jit as _jit
from freefloat.transcription.node_builder import COMPILED_CODE, NodeFunctions
from freefloat.transcription.node_builder import _node_recipe as node_recipe

ROLES = {"jacobian": "jac", "gradient": "grad", "hessian": "hess", "values": "val"}
"""Each node Function's attribute of :class:`NodeFunctions` and the suffix of its name (the
builder names them ``<phase>_node_<suffix>``)."""

PATTERN_FIELDS = (
    "n_local",
    "n_outputs",
    "n_constants",
    "jacobian_rows",
    "jacobian_cols",
    "hessian_rows",
    "hessian_cols",
)
"""What :class:`NodeFunctions` holds besides its Functions: the pattern file's arrays."""

_SIZES = PATTERN_FIELDS[:3]


def cached_compiled(
    phase: Phase,
    flags: Sequence[str],
    batch: int,
    directory: str | os.PathLike[str] | None,
) -> NodeFunctions | None:
    """The compiled node Functions of ``phase`` from the cache, without building them.

    None when a library or the pattern file is missing, unreadable, or does not fit the
    libraries (sizes and numbers of nonzeros are checked): the caller then builds the SX
    Functions, which finds or compiles the libraries as before.
    """
    folder = _jit.cache_directory(directory)
    recipe = node_recipe(phase)
    paths = {
        role: _jit.recipe_library_path(
            f"{phase.name}_node_{suffix}", f"{role}:{recipe}", flags, folder, batch
        )
        for role, suffix in ROLES.items()
    }
    pattern = pattern_path(phase, recipe, folder)
    if not pattern.exists() or not all(path.exists() for path in paths.values()):
        return None
    try:
        with np.load(pattern, allow_pickle=False) as data:
            fields = {name: np.asarray(data[name]) for name in PATTERN_FIELDS}
        loaded = {
            role: ca.external(f"{phase.name}_node_{ROLES[role]}", str(path))
            for role, path in paths.items()
        }
    except (OSError, ValueError, KeyError, RuntimeError):
        return None
    sizes = {name: int(fields[name]) for name in _SIZES}
    patterns = {name: fields[name].astype(np.int64) for name in PATTERN_FIELDS[3:]}
    jacobian, hessian, values = loaded["jacobian"], loaded["hessian"], loaded["values"]

    def per_node(function: ca.Function) -> int:  # a batched library returns a column per node
        return function.nnz_out(0) // function.size2_in(0)

    fits = (
        jacobian.size1_in(0) == sizes["n_local"]
        and jacobian.size1_in(2) == sizes["n_constants"]
        and per_node(jacobian) == patterns["jacobian_rows"].size == patterns["jacobian_cols"].size
        and per_node(hessian) == patterns["hessian_rows"].size == patterns["hessian_cols"].size
        and per_node(values) == sizes["n_outputs"]
    )
    if not fits:
        return None
    return NodeFunctions(
        n_local=sizes["n_local"],
        n_outputs=sizes["n_outputs"],
        n_constants=sizes["n_constants"],
        jacobian=jacobian,
        jacobian_rows=patterns["jacobian_rows"],
        jacobian_cols=patterns["jacobian_cols"],
        gradient=loaded["gradient"],
        hessian=hessian,
        hessian_rows=patterns["hessian_rows"],
        hessian_cols=patterns["hessian_cols"],
        values=values,
        code=COMPILED_CODE,
    )


def save_pattern(
    phase: Phase, functions: NodeFunctions, directory: str | os.PathLike[str] | None
) -> None:
    """Keep ``functions``' sizes and sparsity patterns in the cache for :func:`cached_compiled`
    (once; nothing happens when the cache folder cannot be written)."""
    path = pattern_path(phase, node_recipe(phase), _jit.cache_directory(directory))
    if path.exists():
        return
    buffer = io.BytesIO()
    arrays: dict[str, Any] = {name: np.asarray(getattr(functions, name)) for name in PATTERN_FIELDS}
    np.savez(buffer, allow_pickle=False, **arrays)
    _jit.write_cache_file(path, buffer.getvalue())


def pattern_path(phase: Phase, recipe: str, folder: Path) -> Path:
    """The pattern file of ``phase``'s node Functions (of ``recipe``) in the cache ``folder``."""
    return _jit.recipe_file(f"{phase.name}_node_pattern", recipe, ".npz", folder)
