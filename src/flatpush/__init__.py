"""flatpush: planning and executing pushing manipulation with differential flatness.

A disk-shaped pusher, driven as a unicycle, pushes a rectangular slider across the plane
through a frictionless contact; the quasi-static model (Lefebvre et al., eq. (dk)) is
differentially flat in the slider position, which flatpush uses to plan fast,
collision-free pushes.

The public names are those of the stub ``__init__.pyi``; each loads its module on first
use, so ``import flatpush`` is quick.
"""

from __future__ import annotations

from ._lazy import lazy_package

__all__ = lazy_package(__name__)
