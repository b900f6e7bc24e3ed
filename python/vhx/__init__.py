"""vhx: expansion of sparse stereo hints (WACV 2023), from Python.

NumPy arrays run on the CPU (or, with backend="cuda", through host staging on
the GPU). Objects that expose ``__cuda_array_interface__`` (PyTorch CUDA
tensors, CuPy arrays) or a CUDA ``__dlpack__`` run on the GPU where they are,
without copies, on the stream given as ``stream=`` (default: PyTorch's or
CuPy's current stream); outputs are allocated by the caller's framework
(``torch.empty_like`` / ``cupy.empty_like``) unless ``out=`` is given, and
``out=`` is written in place and returned.

    import numpy as np, vhx
    hints = vhx.read_hints("hints.csv", size=(375, 1242))   # float32 (H, W)
    dense = vhx.graph_expand(hints, radius=20.0)
    vhx.write_image("dense.png", vhx.colorize(dense))

Hint maps are float32 ``(H, W)`` or ``(N, H, W)``; a pixel holds a hint when
it is finite and > 0. Images are uint8 ``(H, W)``, ``(H, W, C)`` or
``(N, H, W, C)``. Bad arguments raise ``ValueError`` / ``TypeError`` with
vhx's message; CUDA failures raise ``RuntimeError``.
"""

import numpy as _np

from . import _vhx

__all__ = [
    "graph_expand", "linear_expand", "downsample_hints", "gsm_modulate", "hint_search_range",
    "confidence_filter", "stereo", "read_hints", "write_hints", "read_image", "write_image",
    "colorize", "cuda_available", "cpu_workspace_bytes", "release_cpu_workspace", "__version__",
]
__version__ = _vhx.__version__
cuda_available = _vhx.cuda_available

_DTYPES = {"<f4": "f4", "|u1": "u1", "=f4": "f4", "f4": "f4", "u1": "u1"}


def _is_device(x):
    if hasattr(x, "__cuda_array_interface__"):
        return True
    dev = getattr(x, "__dlpack_device__", None)
    if dev is not None:
        try:
            return dev()[0] == 2  # kDLCUDA
        except Exception:  # noqa: BLE001 - an object whose method fails is not a device array
            return False
    return False


def _framework_stream(x):
    """The framework's current stream for a device array, as an integer."""
    mod = type(x).__module__.split(".")[0]
    if mod == "torch":
        import torch
        return torch.cuda.current_stream(x.device).cuda_stream
    if mod == "cupy":
        import cupy
        return cupy.cuda.get_current_stream().ptr
    return 0


def _stream_value(stream, like):
    if stream is None:
        return _framework_stream(like)
    if isinstance(stream, int):
        return stream
    for attr in ("cuda_stream", "ptr", "handle"):
        v = getattr(stream, attr, None)
        if isinstance(v, int):
            return v
    raise TypeError("stream must be an int (cudaStream_t) or a torch / CuPy stream")


def _desc(x, name, stream=None):
    """(description dict, array kept alive) for a host or device array."""
    if _is_device(x):
        cai = getattr(x, "__cuda_array_interface__", None)
        if cai is not None:
            typestr = cai["typestr"]
            dtype = _DTYPES.get(typestr, typestr)
            shape = tuple(int(s) for s in cai["shape"])
            item = int(typestr[-1]) if typestr[-1].isdigit() else 1
            strides = cai.get("strides")
            if strides is None:
                strides, acc = [], item
                for s in reversed(shape):
                    strides.insert(0, acc)
                    acc *= s
            return {"ptr": int(cai["data"][0]), "shape": list(shape), "strides": list(strides),
                    "dtype": dtype, "device": "cuda"}, x
        cap = x.__dlpack__(stream=stream) if stream is not None else x.__dlpack__()
        d = _vhx.dlpack_desc(cap)
        return d, (x, cap)
    a = _np.asarray(x)
    if a.dtype == _np.float32:
        dtype = "f4"
    elif a.dtype == _np.uint8:
        dtype = "u1"
    else:
        raise TypeError("%s: float32 (hint maps) or uint8 (images) expected, got %s" % (name, a.dtype))
    # vhx needs contiguous columns (and interleaved channels): copy only then.
    if a.ndim >= 1 and a.shape[-1] > 1 and a.strides[-1] != a.itemsize:
        a = _np.ascontiguousarray(a)
    if any(s < 0 for s in a.strides) or (a.ndim >= 2 and a.strides[-2] % a.itemsize != 0):
        a = _np.ascontiguousarray(a)
    if a.dtype.byteorder == ">":
        a = a.astype(a.dtype.newbyteorder("<"))
    return {"ptr": a.__array_interface__["data"][0], "shape": list(a.shape),
            "strides": list(a.strides), "dtype": dtype, "device": "cpu"}, a


def _empty_like(x, shape=None):
    mod = type(x).__module__.split(".")[0]
    if _is_device(x):
        if mod == "torch":
            import torch
            return torch.empty(shape if shape is not None else x.shape, dtype=torch.float32,
                               device=x.device)
        if mod == "cupy":
            import cupy
            return cupy.empty(shape if shape is not None else x.shape, dtype=cupy.float32)
        raise TypeError("pass out= for device arrays of type %s" % type(x).__name__)
    return _np.empty(shape if shape is not None else _np.shape(x), dtype=_np.float32)


def _check_same_device(a, b, what):
    if _is_device(a) != _is_device(b):
        raise ValueError("%s: host and device arrays cannot be mixed" % what)


def _prepare_out(hints, out, shape=None):
    if out is None:
        return _empty_like(hints, shape)
    _check_same_device(hints, out, "out")
    if not _is_device(out):
        if not isinstance(out, _np.ndarray) or out.dtype != _np.float32:
            raise TypeError("out: a float32 NumPy array is expected")
        if out.ndim >= 1 and out.shape[-1] > 1 and out.strides[-1] != 4:
            raise ValueError("out: columns must be contiguous (it is written in place)")
    return out


def graph_expand(hints, image=None, *, radius=8.0, tau=0.9, order="3d", backend="cpu", out=None,
                 return_stats=False, stream=None):
    """3D radius-graph expansion. Returns ``out`` (and the stats dict
    ``{"nodes", "edges", "filled"}`` with ``return_stats=True``). On the GPU
    the call waits for its stream to learn whether the edges fit (it grows
    its workspace and runs again from the hints when they do not), so there
    ``out`` must not share memory with ``hints`` (ValueError)."""
    out = _prepare_out(hints, out)
    sv = _stream_value(stream, hints) if _is_device(hints) else 0
    hd, hk = _desc(hints, "hints", sv or None)
    od, ok = _desc(out, "out", sv or None)
    idesc, ik = (None, None)
    if image is not None:
        _check_same_device(hints, image, "image")
        idesc, ik = _desc(image, "image", sv or None)
    st = _vhx.graph_expand(hd, idesc, od, float(radius), float(tau), str(order), str(backend), sv)
    del hk, ok, ik
    return (out, st) if return_stats else out


def linear_expand(hints, *, tiles=(8, 16), extrapolate=True, border_tiles=False, backend="cpu",
                  out=None, return_stats=False, stream=None):
    """Tile-wise linear expansion (Lin 3D)."""
    out = _prepare_out(hints, out)
    sv = _stream_value(stream, hints) if _is_device(hints) else 0
    hd, hk = _desc(hints, "hints", sv or None)
    od, ok = _desc(out, "out", sv or None)
    st = _vhx.linear_expand(hd, od, [int(t) for t in tiles], bool(extrapolate), bool(border_tiles),
                            str(backend), sv, bool(return_stats))
    del hk, ok
    return (out, st) if return_stats else out


def downsample_hints(hints, scale, *, mode="nearest", out=None, stream=None):
    """Hints at feature resolution: (.., ceil(H/s), ceil(W/s)), values / s."""
    shape = list(_np.shape(hints) if not _is_device(hints) else hints.shape)
    shape[-2] = -(-shape[-2] // scale)
    shape[-1] = -(-shape[-1] // scale)
    out = _prepare_out(hints, out, tuple(shape))
    sv = _stream_value(stream, hints) if _is_device(hints) else 0
    hd, hk = _desc(hints, "hints", sv or None)
    od, ok = _desc(out, "out", sv or None)
    _vhx.downsample_hints(hd, od, int(scale), str(mode), sv)
    del hk, ok
    return out


def gsm_modulate(volume, hints, *, k=10.0, c=1.0, out=None, stream=None):
    """Guided Stereo Matching's modulation of a cost volume [N][C][D][H][W]
    (in place with out=volume)."""
    out = _prepare_out(volume, out)
    sv = _stream_value(stream, volume) if _is_device(volume) else 0
    vd, vk = _desc(volume, "volume", sv or None)
    od, ok = _desc(out, "out", sv or None)
    hd, hk = _desc(hints, "hints", sv or None)
    _vhx.gsm_modulate(vd, od, hd, float(k), float(c), sv)
    del vk, ok, hk
    return out


def hint_search_range(hints, *, candidates=64, alpha=0.2, dmin=0.0, dmax=192.0, out=None,
                      stream=None):
    """Hint-centred disparity candidates [N][K][H][W]."""
    shp = tuple(_np.shape(hints) if not _is_device(hints) else hints.shape)
    n, h, w = (1,) + shp if len(shp) == 2 else shp
    out = _prepare_out(hints, out, (n, candidates, h, w))
    sv = _stream_value(stream, hints) if _is_device(hints) else 0
    hd, hk = _desc(hints, "hints", sv or None)
    od, ok = _desc(out, "out", sv or None)
    _vhx.hint_search_range(hd, od, float(alpha), float(dmin), float(dmax), int(candidates), sv)
    del hk, ok
    return out


def confidence_filter(features_left, features_right, hints, *, tau=0.9, stream=None):
    """(filtered hints, confidence) from L2-normalised features [N][C][H][W]."""
    filtered = _empty_like(hints)
    confidence = _empty_like(hints)
    sv = _stream_value(stream, hints) if _is_device(hints) else 0
    a, ak = _desc(features_left, "features_left", sv or None)
    b, bk = _desc(features_right, "features_right", sv or None)
    hd, hk = _desc(hints, "hints", sv or None)
    fd, fk = _desc(filtered, "filtered", sv or None)
    cd, ck = _desc(confidence, "confidence", sv or None)
    _vhx.confidence_filter(a, b, hd, fd, cd, float(tau), sv)
    del ak, bk, hk, fk, ck
    return filtered, confidence


def stereo(left, right, hints=None, *, max_disparity=128, paths=8, guidance="gsm", p1=10, p2=120,
           adaptive_p2=True, subpixel=True, lr_tolerance=1, median=True, gsm_k=32, gsm_c=2.0,
           delta=3.0, backend="cpu", out=None, return_stats=False, stream=None):
    """Guided semi-global matching of grey uint8 pairs (H, W) or (N, H, W, 1);
    disparity float32, 0 where invalid. hints: None (unguided) or a hint map."""
    shp = tuple(_np.shape(left) if not _is_device(left) else left.shape)
    out = _prepare_out(left, out, shp[:3] if len(shp) == 4 else shp[:2])
    sv = _stream_value(stream, left) if _is_device(left) else 0
    ld, lk = _desc(left, "left", sv or None)
    rd, rk = _desc(right, "right", sv or None)
    od, ok = _desc(out, "out", sv or None)
    hd, hk = (None, None) if hints is None else _desc(hints, "hints", sv or None)
    opts = dict(max_disparity=int(max_disparity), paths=int(paths), p1=int(p1), p2=int(p2),
                adaptive_p2=bool(adaptive_p2), subpixel=bool(subpixel),
                lr_tolerance=int(lr_tolerance), median=bool(median),
                guidance=str(guidance) if hints is not None else "none", gsm_k=int(gsm_k),
                gsm_c=float(gsm_c), delta=float(delta), backend=str(backend))
    st = _vhx.stereo(ld, rd, hd, od, opts, sv)
    del lk, rk, ok, hk
    return (out, st) if return_stats else out


def read_hints(path, *, size=None):
    """A hint map from .pfm / .png (KITTI x256) / .npy / .csv; size=(rows, cols)
    for a CSV list that does not state it."""
    rows, cols = size if size is not None else (0, 0)
    data, r, c = _vhx.read_hints(str(path), int(rows), int(cols))
    return _np.frombuffer(data, dtype=_np.float32).reshape(r, c).copy()


def write_hints(path, hints):
    """Writes a hint map by extension, atomically."""
    d, k = _desc(_np.ascontiguousarray(hints, dtype=_np.float32), "hints")
    _vhx.write_hints(str(path), d)
    del k


def read_image(path):
    """An image as uint8 (H, W, C) in the file's channel order (BGR for colour)."""
    data, r, c, ch = _vhx.read_image(str(path))
    return _np.frombuffer(data, dtype=_np.uint8).reshape(r, c, ch).copy()


def write_image(path, image):
    """Writes PNG (with OpenCV) or PPM/PGM by extension, atomically."""
    a = _np.ascontiguousarray(image, dtype=_np.uint8)
    d, k = _desc(a, "image")
    _vhx.write_image(str(path), d)
    del k


def colorize(hints, *, vmin=0.0, vmax=0.0):
    """A BGR uint8 picture of a map (the valid values' range unless vmin < vmax)."""
    a = _np.ascontiguousarray(hints, dtype=_np.float32)
    d, k = _desc(a, "map")
    data, r, c = _vhx.colorize(d, float(vmin), float(vmax))
    del k
    return _np.frombuffer(data, dtype=_np.uint8).reshape(r, c, 3).copy()


def cpu_workspace_bytes():
    """Host memory held by this thread's CPU graph-expansion workspace. The CPU
    backend keeps its buffers per thread from call to call, so repeated calls
    on frames of one size allocate nothing; this says how much that is."""
    return int(_vhx.cpu_workspace_bytes())


def release_cpu_workspace():
    """Frees this thread's CPU graph-expansion workspace (the next CPU call
    grows it again)."""
    _vhx.release_cpu_workspace()
