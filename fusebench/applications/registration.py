"""IR/visible (EO) registration from a moving person's head-top, refined by mutual information.

docs/applications.md, thesis ch. 2. The transform maps EO pixel coordinates to IR ones
(x = column, y = row):

    x_IR = k · (cos θ · x_EO − sin θ · y_EO) + Δx
    y_IR = k · (sin θ · x_EO + cos θ · y_EO) + Δy

with θ = 0 unless rotation is asked for. Steps:

1. Per modality and per consecutive frame pair, the SSIM map (``structural_similarity``,
   ``full=True``); changed pixels have SSIM below ``ssim_threshold``; a morphological opening
   removes speckle; each row is filled between its leftmost and rightmost foreground pixel; the
   topmost foreground row gives the head-top (its x is the midpoint of that row's run). For noisy
   real frames the SSIM can be taken on blurred frames (``smoothing``) and the mask reduced to its
   largest connected component (``largest``).
2. Least squares for (k, Δx, Δy) over all frame pairs where both modalities found a head-top.
3. Nelder–Mead refinement maximising the mutual information (256-bin joint histogram,
   :func:`fusebench.metrics.information.mutual_information`) between the IR frames and the warped
   EO frames over the IR changed regions, started at the least-squares estimate; optionally
   coarse to fine (``levels``, see :func:`_refine`); ``measure="gradient"`` maximises the
   normalised gradient field instead, which noisy night-time IR/visible frames need.

:func:`align_pair` runs step 3 alone, coarse to fine over the whole frame, for one still pair,
with the normalised gradient field by default.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import ndimage
from scipy.optimize import minimize
from skimage.metrics import structural_similarity

from ..errors import InputError
from ..metrics.information import HISTOGRAM_BINS, mutual_information

# Initial Nelder–Mead simplex steps for (k, centre x, centre y, θ): about one pixel of motion
# each for a ~100-pixel object, so the search starts local to the least-squares estimate.
SIMPLEX_STEPS = (0.01, 1.0, 1.0, 0.01)
# The changed region is grown by this many pixels for the MI step, so that the figure's edges
# (where misalignment shows) are inside it.
REGION_MARGIN = 3
# Pixels this close to the edge of the EO view (at the start transform) are left out of the MI.
VIEW_MARGIN = 10
# The MI counts as 0 when less than this fraction of its pixel set maps inside the moving view.
MINIMUM_INSIDE = 0.75
# Levels of align_pair's coarse-to-fine search.
PAIR_LEVELS = 3


@dataclass
class Registration:
    """Result of :func:`register` or :func:`align_pair`.

    Attributes
    ----------
    scale, dx, dy : float
        The EO → IR transform ``x_IR = scale·x_EO + dx``, ``y_IR = scale·y_EO + dy``.
    rotation : float
        Rotation θ in radians (0 unless ``rotation=True``).
    least_squares : tuple of float
        ``(scale, dx, dy)`` the MI refinement started from: the head-top least squares, or the
        ``initial`` transform when one was given.
    per_frame : list of dict
        One entry per consecutive frame pair (frames t−1, t), for the distribution plots of
        thesis figs 2.6–2.8: ``"frame"`` (t), ``"ir_head"`` and ``"eo_head"`` (the (x, y) head-tops
        or None), ``"residual"`` ((x, y) of the IR head-top minus the least-squares mapping of the
        EO head-top, or None) and ``"estimate"`` ((k, Δx, Δy) solved from this pair's and the next
        pair's head-tops alone, or None where either is missing or the points coincide).
    warped : list of ndarray
        The EO frames warped into the IR frame geometry with the final transform (NaN outside the
        EO field of view).
    mutual_information : float
        MI (bits) over the pixels of the refinement (changed regions or whole frames) at the
        final transform.
    """

    scale: float
    dx: float
    dy: float
    rotation: float
    least_squares: tuple[float, float, float]
    per_frame: list[dict] = field(repr=False)
    warped: list[np.ndarray] = field(repr=False)
    mutual_information: float = 0.0


def _inverse_map(
    scale: float, dx: float, dy: float, rotation: float
) -> tuple[np.ndarray, np.ndarray]:
    """(matrix, offset) taking an IR (row, col) to its EO (row, col): x_EO = R(−θ)(x_IR − Δ)/k."""
    cos, sin = math.cos(rotation), math.sin(rotation)
    matrix = np.array([[cos, -sin], [sin, cos]]) / scale
    return matrix, -matrix @ np.array([dy, dx])


def warp(
    image: np.ndarray,
    scale: float,
    dx: float,
    dy: float,
    shape: tuple[int, int],
    rotation: float = 0.0,
    order: int = 1,
) -> np.ndarray:
    """Resample an EO image into the IR frame geometry (see the module docstring for the map).

    Parameters
    ----------
    image : ndarray
        2-D EO image.
    scale, dx, dy, rotation : float
        The EO → IR transform; rotation in radians.
    shape : tuple of int
        (rows, columns) of the IR frame.
    order : int
        Spline order of the interpolation (1 = bilinear).

    Returns
    -------
    ndarray of float64
        ``shape``; NaN where the IR pixel maps outside the EO image.
    """
    # affine_transform maps each output (row, col) to an input position: the inverse transform
    matrix, offset = _inverse_map(scale, dx, dy, rotation)
    return ndimage.affine_transform(
        np.asarray(image, dtype=np.float64),
        matrix,
        offset,
        output_shape=tuple(shape),
        order=order,
        mode="constant",
        cval=np.nan,
    )


def changed_region(
    previous: np.ndarray,
    current: np.ndarray,
    data_range: float,
    ssim_threshold: float = 0.6,
    opening: int = 3,
    smoothing: float = 0.0,
    largest: bool = False,
) -> np.ndarray:
    """Pixels changed between two frames: SSIM below the threshold, opened, rows filled.

    Parameters
    ----------
    previous, current : ndarray
        Consecutive 2-D frames of one modality.
    data_range : float
        L of the frames (for SSIM's constants).
    ssim_threshold : float
        Pixels whose local SSIM is below this are changed.
    opening : int
        Side of the square structuring element of the opening (0 or 1: no opening).
    smoothing : float
        σ in pixels of a Gaussian blur of both frames before the SSIM (0: none).
    largest : bool
        Keep only the largest 8-connected component of the opened changed pixels.

    Returns
    -------
    ndarray of bool
    """
    if smoothing > 0:
        # pixel noise decorrelates SSIM's 7×7 windows wherever the scene is flat; the blur
        # averages it out while a person-sized change survives
        previous = ndimage.gaussian_filter(np.asarray(previous, dtype=np.float64), smoothing)
        current = ndimage.gaussian_filter(np.asarray(current, dtype=np.float64), smoothing)
    _, similarity = structural_similarity(previous, current, data_range=data_range, full=True)
    changed = similarity < ssim_threshold
    if opening > 1:
        changed = ndimage.binary_opening(changed, structure=np.ones((opening, opening), bool))
    if largest and changed.any():
        labels, count = ndimage.label(changed, structure=np.ones((3, 3), bool))
        sizes = np.bincount(labels.ravel(), minlength=count + 1)[1:]
        changed = labels == 1 + int(np.argmax(sizes))
    filled = np.zeros_like(changed)
    for row in np.flatnonzero(changed.any(axis=1)):
        columns = np.flatnonzero(changed[row])
        filled[row, columns[0] : columns[-1] + 1] = True
    return filled


def head_top(region: np.ndarray) -> tuple[float, float] | None:
    """(x, y) of the topmost foreground row's run midpoint, or None for an empty region."""
    rows = np.flatnonzero(region.any(axis=1))
    if rows.size == 0:
        return None
    columns = np.flatnonzero(region[rows[0]])
    return (float(columns[0] + columns[-1]) / 2.0, float(rows[0]))


def least_squares_transform(eo_points, ir_points) -> tuple[float, float, float]:
    """(k, Δx, Δy) minimising Σ |p_IR − (k·p_EO + Δ)|² over (x, y) point pairs.

    Raises
    ------
    InputError
        With fewer than two distinct EO points (k is then undetermined).
    """
    eo = np.asarray(eo_points, dtype=np.float64).reshape(-1, 2)
    ir = np.asarray(ir_points, dtype=np.float64).reshape(-1, 2)
    if len(eo) < 2 or np.ptp(eo, axis=0).max() == 0:
        raise InputError(
            "registration needs head-tops at two or more distinct positions; "
            f"found {len(eo)} usable frame pair(s)"
        )
    count = len(eo)
    design = np.zeros((2 * count, 3))
    design[:count, 0], design[:count, 1] = eo[:, 0], 1.0
    design[count:, 0], design[count:, 2] = eo[:, 1], 1.0
    solution, *_ = np.linalg.lstsq(design, np.concatenate([ir[:, 0], ir[:, 1]]), rcond=None)
    return tuple(float(v) for v in solution)


def _as_image(image, label: str, caller: str) -> np.ndarray:
    """``image`` as a finite 2-D float64 array, or InputError naming ``label``."""
    try:
        array = np.asarray(image, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError(f"{caller}: {label} must be a 2-D array ({exc})") from None
    if array.ndim != 2:
        raise InputError(f"{caller}: {label} is {array.ndim}-D, not 2-D")
    if not np.isfinite(array).all():
        raise InputError(f"{caller}: {label} holds NaN or Inf")
    return array


def _as_frames(frames, name: str) -> list[np.ndarray]:
    try:
        frames = list(frames)
    except TypeError:
        raise InputError(f"register: {name} must be a list of 2-D arrays") from None
    arrays = [
        _as_image(frame, f"{name}[{index}]", "register") for index, frame in enumerate(frames)
    ]
    for index, array in enumerate(arrays):
        if array.shape != arrays[0].shape:
            raise InputError(
                f"register: {name}[{index}] has shape {array.shape}, "
                f"{name}[0] has {arrays[0].shape}"
            )
    return arrays


def _per_frame(ir_heads, eo_heads, transform) -> list[dict]:
    scale, dx, dy = transform
    entries = []
    for index, (ir_head, eo_head) in enumerate(zip(ir_heads, eo_heads)):
        residual = None
        if ir_head is not None and eo_head is not None:
            residual = (ir_head[0] - scale * eo_head[0] - dx, ir_head[1] - scale * eo_head[1] - dy)
        entries.append(
            {
                "frame": index + 1,
                "ir_head": ir_head,
                "eo_head": eo_head,
                "residual": residual,
                "estimate": None,
            }
        )
    for entry, following in zip(entries, entries[1:]):
        pairs = [(e["eo_head"], e["ir_head"]) for e in (entry, following)]
        if all(None not in pair for pair in pairs) and pairs[0][0] != pairs[1][0]:
            entry["estimate"] = least_squares_transform(
                [p[0] for p in pairs], [p[1] for p in pairs]
            )
    return entries


def _gradient_field(
    frame: np.ndarray, sigma: float, data_range: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """Gaussian-derivative gradient (∂/∂row, ∂/∂col) of a frame and its softening ε.

    ε is the median gradient magnitude, but at least L/1000: in a frame that is flat over half its
    area the median is 0.
    """
    rows = ndimage.gaussian_filter(frame, sigma, order=(1, 0))
    columns = ndimage.gaussian_filter(frame, sigma, order=(0, 1))
    return rows, columns, max(float(np.median(np.hypot(rows, columns))), data_range / 1000)


def _refine(
    fixed,
    moving,
    masks,
    start,
    *,
    rotation: bool,
    data_range: float,
    bins: int,
    levels: int,
    refine: bool = True,
    measure: str = "mi",
) -> tuple[tuple[float, float, float, float], float]:
    """Maximise the similarity of fixed frames and warped moving frames, coarse to fine.

    Level ``l`` runs from ``levels − 1`` down to 0 and scores the masks' pixels with ``measure``:

    * ``"mi"``: every 2^l-th pixel of both frames blurred by a Gaussian of σ = 2^l / 2 pixels, MI
      with ``bins / 2^l`` bins per axis (so about as many pixel pairs fall in each joint bin as at
      level 0), bilinear interpolation; level 0 is the plain MI of docs/applications.md.
    * ``"gradient"``: the normalised gradient field measure (Haber & Modersitzki 2006), the mean
      over the pixels of cos² of the angle between the two gradients, each gradient's length
      softened by ε (its frame's median gradient magnitude, see :func:`_gradient_field`) so that
      noise-sized gradients count little; cos² ignores the contrast's sign, which differs
      between IR and visible images.
      Gradients are Gaussian derivatives at σ = 2^l pixels (σ = 1 at level 0: sensor noise
      dominates single-pixel differences of night-time frames), sampled every 2^(l+1)-th pixel,
      and the moving ones are interpolated by cubic splines (bilinear interpolation smooths by an
      amount that depends on the sub-pixel shift, which pins the search to whole pixels).

    Each level runs Nelder–Mead, restarted once, from the previous level's optimum over (k, fixed
    position of the moving frame's centre, θ), with simplex steps 2^l times
    :data:`SIMPLEX_STEPS`.

    Parameters
    ----------
    fixed, moving : list of ndarray
        Paired frames (IR and EO); one shape within each list.
    masks : list of ndarray of bool
        Per pair, the fixed-frame pixels the measure is taken over.
    start : tuple of float
        (k, Δx, Δy) to start from (θ starts at 0).
    rotation : bool
        Also search θ.
    data_range : float
        L; the histograms span ``[0, L]``.
    bins : int
        Bins per axis of the joint histogram at level 0.
    levels : int
        Pyramid levels (1: level 0 only).
    refine : bool
        Search at all; False evaluates the MI at ``start``.
    measure : {"mi", "gradient"}
        The similarity maximised.

    Returns
    -------
    transform : tuple of float
        (k, Δx, Δy, θ).
    information : float
        MI (bits) at level 0 over the masks at the transform (whatever ``measure`` was).
    """
    if measure not in ("mi", "gradient"):
        raise InputError(f"registration: measure must be 'mi' or 'gradient', not {measure!r}")
    # A fixed pixel set, well inside the moving view at the start: MI's estimate rises as the
    # pixel count falls, so letting pixels drop out at the border would pull the search off the
    # optimum.
    in_view = np.isfinite(warp(np.zeros(moving[0].shape), *start, fixed[0].shape))
    in_view = ndimage.binary_erosion(in_view, iterations=VIEW_MARGIN)
    masks = [mask & in_view for mask in masks]

    # The search runs over (k, fixed position of the moving centre, θ): about the origin a change
    # of k also moves the image centre, so (k, Δx, Δy) would be strongly coupled for Nelder–Mead.
    centre = (np.array(moving[0].shape[::-1], dtype=np.float64) - 1.0) / 2.0

    def to_transform(params):
        scale, theta = params[0], (params[3] if len(params) > 3 else 0.0)
        cos, sin = math.cos(theta), math.sin(theta)
        rotated = scale * np.array(
            [cos * centre[0] - sin * centre[1], sin * centre[0] + cos * centre[1]]
        )
        return (float(scale), *(float(v) for v in params[1:3] - rotated), float(theta))

    def objective(level, measure):
        """The measure at one pyramid level as a function of the search parameters."""
        # a gradient field smoothed at σ varies little within 2σ: sample it that sparsely
        stride = 2 ** (level + (measure == "gradient"))
        grid = np.zeros(fixed[0].shape, bool)
        grid[::stride, ::stride] = True
        sampled = [mask & grid for mask in masks]
        points = [np.array(np.nonzero(where), dtype=np.float64) for where in sampled]
        if measure == "mi":
            if level:
                fixed_level = [ndimage.gaussian_filter(frame, stride / 2) for frame in fixed]
                moving_level = [[ndimage.gaussian_filter(frame, stride / 2)] for frame in moving]
            else:
                fixed_level, moving_level = fixed, [[frame] for frame in moving]
            fixed_values = np.concatenate(
                [frame[where] for frame, where in zip(fixed_level, sampled)]
            )
            level_bins, order = max(bins // stride, 2), 1
        else:
            sigma = stride / 2
            fields = [_gradient_field(frame, sigma, data_range) for frame in fixed]
            fixed_values = np.concatenate(
                [
                    np.stack([rows[where], columns[where]]) / epsilon
                    for (rows, columns, epsilon), where in zip(fields, sampled)
                ],
                axis=1,
            )
            # the moving gradients, divided by their ε, as cubic-spline coefficients
            moving_level = []
            for frame in moving:
                rows, columns, epsilon = _gradient_field(frame, sigma, data_range)
                moving_level.append(
                    [
                        ndimage.spline_filter(rows / epsilon),
                        ndimage.spline_filter(columns / epsilon),
                    ]
                )
            order = 3

        def similarity(params) -> float:
            scale, dx, dy, theta = to_transform(params)
            if scale <= 0:
                return 0.0
            matrix, offset = _inverse_map(scale, dx, dy, theta)
            values = np.concatenate(
                [
                    np.stack(
                        [
                            ndimage.map_coordinates(
                                component,
                                matrix @ where + offset[:, None],
                                order=order,
                                mode="constant",
                                cval=np.nan,
                                prefilter=False,
                            )
                            for component in components
                        ]
                    )
                    for components, where in zip(moving_level, points)
                ],
                axis=1,
            )
            inside = np.isfinite(values).all(axis=0)
            # far from the start most of the pixel set leaves the moving view, and MI read off
            # the few pixels left is biased high: such transforms count as no information
            if not inside.any() or inside.mean() < MINIMUM_INSIDE:
                return 0.0
            if measure == "mi":
                return mutual_information(
                    fixed_values[inside], values[0, inside], data_range, level_bins
                )
            # the gradient vectors' directions are rotated with the frame
            if theta:
                cos, sin = math.cos(theta), math.sin(theta)
                values = np.array([[cos, sin], [-sin, cos]]) @ values
            # with the gradients in units of their ε: (∇F·∇M)² / ((|∇F|² + ε_F²)(|∇M|² + ε_M²))
            f, m = fixed_values[:, inside], values[:, inside]
            dot = (f * m).sum(axis=0)
            return float(
                np.mean(dot**2 / ((1.0 + (f**2).sum(axis=0)) * (1.0 + (m**2).sum(axis=0))))
            )

        return similarity

    params = np.array(
        [start[0], *(start[0] * centre + np.asarray(start[1:])), *((0.0,) if rotation else ())]
    )
    for level in reversed(range(levels) if refine else ()):
        similarity = objective(level, measure)
        steps = np.array(SIMPLEX_STEPS[: len(params)]) * 2**level
        for _ in range(2):
            # a restart from the first optimum rebuilds a simplex that may have collapsed early
            simplex = np.vstack([params] + [params + np.diag(steps)[i] for i in range(len(params))])
            result = minimize(
                lambda p, similarity=similarity: -similarity(p),
                params,
                method="Nelder-Mead",
                options={
                    "initial_simplex": simplex,
                    "xatol": 1e-3 * 2**level,
                    "fatol": 1e-4,
                    "maxiter": 400,
                },
            )
            # keep the current point when the search found nothing better (a flat landscape)
            if -result.fun > similarity(params):
                params = result.x
    return to_transform(params), objective(0, "mi")(params)


def register(
    ir_frames,
    eo_frames,
    *,
    ssim_threshold: float = 0.6,
    opening: int = 3,
    smoothing: float = 0.0,
    largest: bool = False,
    refine: bool = True,
    rotation: bool = False,
    data_range: float = 255.0,
    initial: tuple[float, float, float] | None = None,
    bins: int = HISTOGRAM_BINS,
    levels: int = 1,
    measure: str = "mi",
) -> Registration:
    """Register an EO frame sequence to a synchronised IR one (docs/applications.md, thesis ch. 2).

    Parameters
    ----------
    ir_frames, eo_frames : list of ndarray
        Equally many 2-D frames (at least 2), one shape within each modality.
    ssim_threshold : float
        Changed pixels have local SSIM to the previous frame below this.
    opening : int
        Side of the square opening element applied to the changed pixels.
    smoothing : float
        σ (pixels) of a Gaussian blur of the frames before the SSIM of the change mask.
    largest : bool
        Keep only the largest connected component of each change mask.
    refine : bool
        Refine the least-squares estimate by maximising mutual information.
    rotation : bool
        Let the refinement also estimate a rotation θ (started at 0).
    data_range : float
        L of the frames: SSIM constants and the MI histogram span ``[0, L]``.
    initial : tuple of float, optional
        (k, Δx, Δy) to start the refinement from instead of the head-top least squares (for
        scenes without a moving person). MI is then computed over whole frames.
    bins : int
        Bins per axis of the MI joint histogram.
    levels : int
        Levels of the coarse-to-fine MI search (1: full resolution only).
    measure : {"mi", "gradient"}
        The similarity the refinement maximises (see :func:`_refine`): the plain MI of the grey
        levels, or the normalised gradient field.

    Returns
    -------
    Registration

    Raises
    ------
    InputError
        Unequal frame counts, fewer than 2 frames, frames that are not 2-D or differ in shape,
        or (without ``initial``) fewer than two distinct head-tops found or head-tops whose least
        squares gives a scale ≤ 0 (the modalities' head-tops do not correspond); an unknown
        ``measure``.
    """
    ir = _as_frames(ir_frames, "ir_frames")
    eo = _as_frames(eo_frames, "eo_frames")
    if len(ir) != len(eo):
        raise InputError(f"register: {len(ir)} IR frames but {len(eo)} EO frames")
    if len(ir) < 2:
        raise InputError(f"register: needs at least 2 frames per modality, got {len(ir)}")
    ir_regions = [
        changed_region(a, b, data_range, ssim_threshold, opening, smoothing, largest)
        for a, b in zip(ir, ir[1:])
    ]
    eo_regions = [
        changed_region(a, b, data_range, ssim_threshold, opening, smoothing, largest)
        for a, b in zip(eo, eo[1:])
    ]
    ir_heads = [head_top(region) for region in ir_regions]
    eo_heads = [head_top(region) for region in eo_regions]
    usable = [(e, i) for e, i in zip(eo_heads, ir_heads) if e is not None and i is not None]
    if initial is None:
        least = least_squares_transform([e for e, _ in usable], [i for _, i in usable])
        if least[0] <= 0:
            raise InputError(
                f"register: the IR and EO head-tops do not correspond (least "
                f"squares gives scale {least[0]:.3g}); pass initial=(k, dx, dy)"
            )
    else:
        least = tuple(float(v) for v in initial)
    per_frame = _per_frame(ir_heads, eo_heads, least)

    if initial is None:
        # frames t−1 and t changed in region t−1: it belongs to frame t, grown by a margin so
        # that the figure's edges (where misalignment shows) are inside it (with ``initial``:
        # whole frames, since without a person the changed pixels are noise)
        grown = [ndimage.binary_dilation(region, iterations=REGION_MARGIN) for region in ir_regions]
        masks = [np.zeros(ir[0].shape, bool)] + grown
    else:
        masks = [np.ones(ir[0].shape, bool)] * len(ir)
    (scale, dx, dy, theta), information = _refine(
        ir,
        eo,
        masks,
        least,
        rotation=rotation,
        data_range=data_range,
        bins=bins,
        levels=levels,
        refine=refine,
        measure=measure,
    )
    warped = [warp(frame, scale, dx, dy, ir[0].shape, theta) for frame in eo]
    return Registration(
        scale=scale,
        dx=dx,
        dy=dy,
        rotation=theta,
        least_squares=least,
        per_frame=per_frame,
        warped=warped,
        mutual_information=information,
    )


def align_pair(
    fixed,
    moving,
    *,
    data_range: float = 255.0,
    initial: tuple[float, float, float] = (1.0, 0.0, 0.0),
    rotation: bool = False,
    bins: int = HISTOGRAM_BINS,
    measure: str = "gradient",
) -> Registration:
    """Register one still image to another by maximising a similarity over the whole frame.

    The coarse-to-fine search of :func:`register` (:data:`PAIR_LEVELS` levels) from ``initial``;
    for a fusion sample's sources, which are one view each and have no moving person. The
    default measure is the normalised gradient field: on a single noisy night-time pair the MI of
    the grey levels is flat enough that its optimum wanders (scales 0.94–1.05 on TNO pairs that
    are registered up to a few pixels).

    Parameters
    ----------
    fixed, moving : ndarray
        2-D images (e.g. a sample's first source and another one); shapes may differ.
    data_range : float
        L of the images; the MI histograms span ``[0, L]``.
    initial : tuple of float
        (k, Δx, Δy) to start from: ``x_fixed = k·x_moving + Δx`` (the identity by default).
    rotation : bool
        Also estimate a rotation θ (started at 0).
    bins : int
        Bins per axis of the MI joint histogram at full resolution (``measure="mi"``).
    measure : {"gradient", "mi"}
        The similarity maximised (see :func:`_refine`): the normalised gradient field, or the
        MI of the grey levels.

    Returns
    -------
    Registration
        The moving → fixed transform; ``least_squares`` is ``initial``, ``per_frame`` empty,
        ``warped`` the moving image warped into the fixed geometry (NaN outside its view).

    Raises
    ------
    InputError
        An image that is not 2-D or holds NaN or Inf, or an unknown ``measure``.
    """
    fixed_image = _as_image(fixed, "fixed", "align_pair")
    moving_image = _as_image(moving, "moving", "align_pair")
    start = tuple(float(v) for v in initial)
    (scale, dx, dy, theta), information = _refine(
        [fixed_image],
        [moving_image],
        [np.ones(fixed_image.shape, bool)],
        start,
        rotation=rotation,
        data_range=data_range,
        bins=bins,
        levels=PAIR_LEVELS,
        measure=measure,
    )
    return Registration(
        scale=scale,
        dx=dx,
        dy=dy,
        rotation=theta,
        least_squares=start,
        per_frame=[],
        warped=[warp(moving_image, scale, dx, dy, fixed_image.shape, theta)],
        mutual_information=information,
    )


TRANSFORM_FORMULA = (
    "x_IR = scale*(cos(rotation)*x_EO - sin(rotation)*y_EO) + dx, "
    "y_IR = scale*(sin(rotation)*x_EO + cos(rotation)*y_EO) + dy "
    "(pixels, x = column, y = row, rotation in radians)"
)


def transform_errors(estimate, truth) -> dict[str, float]:
    """Estimate − truth of (k, Δx, Δy): the scale in percent of the true one, shifts in pixels."""
    return {
        "scale_percent": 100.0 * (estimate[0] / truth[0] - 1.0),
        "dx": estimate[1] - truth[1],
        "dy": estimate[2] - truth[2],
    }


def estimate_spread(per_frame) -> dict | None:
    """Median and IQR of the per-frame-pair (k, Δx, Δy) estimates.

    Parameters
    ----------
    per_frame : list of dict
        :attr:`Registration.per_frame`.

    Returns
    -------
    dict or None
        ``"count"`` (frame pairs with an estimate) and per ``"scale"``, ``"dx"`` and ``"dy"`` a
        dict of ``"median"`` and ``"iqr"``; None when no frame pair has an estimate.
    """
    estimates = np.array(
        [entry["estimate"] for entry in per_frame if entry["estimate"] is not None], dtype=float
    ).reshape(-1, 3)
    if not len(estimates):
        return None
    spread: dict = {"count": int(len(estimates))}
    for name, values in zip(("scale", "dx", "dy"), estimates.T):
        low, median, high = np.percentile(values, [25, 50, 75])
        spread[name] = {"median": float(median), "iqr": float(high - low)}
    return spread


def registration_record(
    result: Registration,
    frames=(),
    *,
    data_range: float,
    initial: tuple[float, float, float] | None = None,
    truth: tuple[float, float, float] | None = None,
    refined: bool = True,
) -> dict:
    """A registration as a JSON-ready record (``fusebench register`` writes it as transform.json).

    Parameters
    ----------
    result : Registration
        What :func:`register` returned.
    frames : sequence of (path, path, path)
        The IR file, EO file and warped file of each frame pair, recorded as given.
    data_range : float
        L of the frames.
    initial : tuple of float, optional
        The ``initial`` (k, Δx, Δy) passed to :func:`register`.
    truth : tuple of float, optional
        The known (k, Δx, Δy): the record then holds the errors of the estimate and of the least
        squares (:func:`transform_errors`).
    refined : bool
        Whether :func:`register` refined the start transform.

    Returns
    -------
    dict
        The transform (``"scale"``, ``"dx"``, ``"dy"``, ``"rotation"``, the formula in
        ``"transform"``), the start (``"least_squares"``, ``"initial"``, ``"refined"``),
        ``"truth"`` and ``"errors"`` (None without a truth), ``"mutual_information"``,
        ``"data_range"``, ``"per_frame_spread"`` (:func:`estimate_spread`), ``"frames"`` and
        ``"per_frame"`` (:attr:`Registration.per_frame`).
    """

    def named(transform):
        return None if transform is None else dict(zip(("scale", "dx", "dy"), transform))

    least = result.least_squares
    errors = (
        None
        if truth is None
        else {
            "estimate": transform_errors((result.scale, result.dx, result.dy), truth),
            "least_squares": transform_errors(least, truth),
        }
    )
    return {
        "transform": TRANSFORM_FORMULA,
        "scale": result.scale,
        "dx": result.dx,
        "dy": result.dy,
        "rotation": result.rotation,
        "least_squares": named(least),
        "initial": named(initial),
        "refined": refined,
        "truth": named(truth),
        "errors": errors,
        "mutual_information": result.mutual_information,
        "data_range": data_range,
        "per_frame_spread": estimate_spread(result.per_frame),
        "frames": [
            {"ir": str(ir), "eo": str(eo), "warped": str(warped)} for ir, eo, warped in frames
        ],
        "per_frame": [
            {key: entry[key] for key in ("frame", "ir_head", "eo_head", "residual", "estimate")}
            for entry in result.per_frame
        ],
    }
