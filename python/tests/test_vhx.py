"""Tests of the vhx Python module: NumPy on the CPU here and in CI; PyTorch /
CuPy CUDA tensors on a GPU machine (skipped, saying why, elsewhere)."""
import os

import numpy as np
import pytest

import vhx


def spec_example():
    h = np.zeros((5, 12), np.float32)
    h[2, 5], h[2, 9] = 10.0, 14.0
    return h


def random_hints(rng, shape, density):
    h = np.zeros(shape, np.float32)
    m = rng.random(shape) < density
    h[m] = rng.uniform(1.0, 60.0, m.sum()).astype(np.float32)
    return h


# ---- NumPy ------------------------------------------------------------------------

def test_graph_expand_spec_example_and_stats():
    out, st = vhx.graph_expand(spec_example(), return_stats=True)
    assert out.dtype == np.float32 and out.shape == (5, 12)
    assert list(out[2, 5:10]) == [10.0, 11.0, 12.0, 13.0, 14.0]
    assert st == {"nodes": 2, "edges": 1, "filled": 3}
    assert np.count_nonzero(out) == 5


def test_out_is_written_in_place_and_returned():
    out = np.full((5, 12), -1.0, np.float32)
    got = vhx.graph_expand(spec_example(), out=out)
    assert got is out
    assert out[2, 7] == 12.0 and out[0, 0] == 0.0


def test_batches_and_strided_views_equal_frame_by_frame():
    rng = np.random.default_rng(3)
    batch = random_hints(rng, (3, 40, 50), 0.05)
    img = rng.integers(0, 256, (3, 40, 50, 3), dtype=np.uint8)
    got = vhx.graph_expand(batch, img, radius=6.0)
    for f in range(3):
        one = vhx.graph_expand(np.ascontiguousarray(batch[f]), img[f], radius=6.0)
        assert np.array_equal(got[f], one)
    # A strided (sliced) input: the rows are not packed; no copy is needed.
    big = random_hints(rng, (60, 80), 0.05)
    view = big[5:45, 10:70]
    assert not view.flags["C_CONTIGUOUS"]
    assert np.array_equal(vhx.linear_expand(view), vhx.linear_expand(view.copy()))
    # Columns that are not contiguous (a transposed view) are copied.
    t = big.T
    assert np.array_equal(vhx.graph_expand(t), vhx.graph_expand(np.ascontiguousarray(t)))


def test_cpu_workspace_is_kept_per_thread_and_changes_no_result():
    import threading
    rng = np.random.default_rng(11)
    big = random_hints(rng, (120, 160), 0.05)
    small = random_hints(rng, (30, 40), 0.1)
    vhx.release_cpu_workspace()
    assert vhx.cpu_workspace_bytes() == 0
    first = vhx.graph_expand(big, radius=12.0)
    assert vhx.cpu_workspace_bytes() > 0
    # From its second call on (when the sort's second array is kept too) a
    # frame seen before grows nothing; a smaller frame in between keeps the
    # larger buffers and leaves no trace in the results.
    assert np.array_equal(vhx.graph_expand(big, radius=12.0), first)
    held = vhx.cpu_workspace_bytes()
    assert np.array_equal(vhx.graph_expand(small, radius=12.0),
                          vhx.graph_expand(small.copy(), radius=12.0))
    again = vhx.graph_expand(big, radius=12.0)
    assert vhx.cpu_workspace_bytes() == held
    assert np.array_equal(first, again)
    # Another thread has a workspace of its own (empty until it expands).
    seen = []
    t = threading.Thread(target=lambda: seen.append(vhx.cpu_workspace_bytes()))
    t.start()
    t.join()
    assert seen == [0]
    vhx.release_cpu_workspace()
    assert vhx.cpu_workspace_bytes() == 0
    assert np.array_equal(vhx.graph_expand(big, radius=12.0), first)
    # The spec's example after all that: a workspace never changes a result.
    assert list(vhx.graph_expand(spec_example())[2, 5:10]) == [10.0, 11.0, 12.0, 13.0, 14.0]


def test_linear_expand_options():
    h = np.zeros((16, 16), np.float32)
    h[2, 2], h[2, 6], h[6, 2] = 5.0, 6.0, 7.0
    out, st = vhx.linear_expand(h, tiles=(8,), return_stats=True)
    # Row 2 (two hints) fills, then column 2 (now two hints); the other
    # columns hold one hint each and stay: 15 pixels, 12 of them new.
    assert st["nodes"] == 3 and st["filled"] == 12
    assert np.count_nonzero(out[:8, :8]) == 15 and np.all(out[2, :8] > 0) and np.all(out[:8, 2] > 0)
    no_ex = vhx.linear_expand(h, tiles=(8,), extrapolate=False)
    assert np.count_nonzero(no_ex) < np.count_nonzero(out)


def test_bad_arguments_raise_value_and_type_errors_with_vhx_messages():
    with pytest.raises(ValueError, match="radius must be finite and > 0"):
        vhx.graph_expand(spec_example(), radius=-1.0)
    with pytest.raises(TypeError, match="float32"):
        vhx.graph_expand(spec_example().astype(np.float64))
    with pytest.raises(ValueError, match="order"):
        vhx.graph_expand(spec_example(), order="4d")
    with pytest.raises(ValueError, match="image is"):
        vhx.graph_expand(spec_example(), np.zeros((4, 12, 3), np.uint8))
    with pytest.raises(ValueError, match="tile size"):
        vhx.linear_expand(spec_example(), tiles=(8, 0))
    with pytest.raises(ValueError, match="shape"):
        vhx.graph_expand(np.zeros(7, np.float32))


def test_guidance_operators_follow_their_formulas():
    rng = np.random.default_rng(5)
    h = random_hints(rng, (2, 24, 32), 0.1)
    small = vhx.downsample_hints(h, 4)
    assert small.shape == (2, 6, 8)
    assert np.allclose(small, np.where(h[:, ::4, ::4] > 0, h[:, ::4, ::4] / 4, 0))
    vol = rng.random((2, 1, 16, 6, 8), dtype=np.float32)
    g = vhx.gsm_modulate(vol, small, k=10.0, c=1.0)
    d = np.arange(16, dtype=np.float32).reshape(1, 1, 16, 1, 1)
    hv = small[:, None, None]
    v = (hv > 0).astype(np.float32)
    want = (1 - v + v * 10.0 * np.exp(-((d - hv) ** 2) / 2.0)) * vol
    assert np.allclose(g, want, rtol=1e-5, atol=1e-6)
    cand = vhx.hint_search_range(small, candidates=5)
    assert cand.shape == (2, 5, 6, 8)


def test_stereo_on_a_shifted_texture():
    rng = np.random.default_rng(11)
    right = rng.integers(0, 256, (40, 80), dtype=np.uint8)
    left = np.empty_like(right)
    left[:, 7:] = right[:, :-7]
    left[:, :7] = right[:, :1]
    disp, st = vhx.stereo(left, right, max_disparity=16, return_stats=True)
    inner = disp[:, 12:]
    assert np.mean(np.abs(inner - 7.0) <= 1.0) > 0.9
    assert st["pixels"] == 40 * 80
    hints = np.zeros((40, 80), np.float32)
    hints[::5, ::9] = 7.0
    guided, gst = vhx.stereo(left, right, hints, max_disparity=16, return_stats=True)
    assert gst["guided"] == np.count_nonzero(hints)
    assert np.mean(np.abs(guided[:, 12:] - 7.0) <= 1.0) >= np.mean(np.abs(inner - 7.0) <= 1.0)
    with pytest.raises(ValueError, match="max_disparity"):
        vhx.stereo(left, right, max_disparity=300)


def test_files_and_pictures(tmp_path):
    h = spec_example()
    for ext in ("pfm", "npy", "csv"):
        p = tmp_path / ("h." + ext)
        vhx.write_hints(p, h)
        assert np.array_equal(vhx.read_hints(p), h)
    pic = vhx.colorize(vhx.graph_expand(h))
    assert pic.shape == (5, 12, 3) and pic.dtype == np.uint8
    vhx.write_image(tmp_path / "p.ppm", pic)
    assert vhx.read_image(tmp_path / "p.ppm").shape == (5, 12, 3)
    with pytest.raises(ValueError, match="missing.pfm"):
        vhx.read_hints(tmp_path / "missing.pfm")


def test_real_scene_when_the_data_set_is_there():
    data = os.environ.get("VHX_TEST_DATA", "")
    teddy = os.path.join(data, "middlebury2003", "teddy")
    if not os.path.isdir(teddy):
        pytest.skip("no data set at %r (set VHX_TEST_DATA)" % data)
    left = vhx.read_image(os.path.join(teddy, "im2.png"))
    rng = np.random.default_rng(1)
    hints = random_hints(rng, left.shape[:2], 0.004)
    out, st = vhx.graph_expand(hints, left, return_stats=True)
    assert st["filled"] > 0 and st["nodes"] == np.count_nonzero(hints)


# ---- CUDA tensors ------------------------------------------------------------------

def torch_cuda():
    try:
        import torch
    except ImportError:
        pytest.skip("PyTorch is not installed")
    if not torch.cuda.is_available():
        pytest.skip("no CUDA device for PyTorch")
    if not vhx.cuda_available():
        pytest.skip("this vhx build has no usable CUDA backend")
    return torch


def test_torch_cuda_tensors_equal_the_cpu_bit_for_bit_without_copies():
    torch = torch_cuda()
    rng = np.random.default_rng(7)
    for shape, density in (((1, 60, 80), 0.05), ((3, 37, 53), 0.2), ((2, 120, 160), 0.01)):
        h = random_hints(rng, shape, density)
        img = rng.integers(0, 256, shape + (3,), dtype=np.uint8)
        want, wst = vhx.graph_expand(h, img, radius=8.0, return_stats=True)
        th = torch.from_numpy(h).cuda()
        ti = torch.from_numpy(img).cuda()
        out = torch.full_like(th, -1.0)
        ptr = out.data_ptr()
        got, gst = vhx.graph_expand(th, ti, radius=8.0, out=out, return_stats=True)
        assert got is out and got.data_ptr() == ptr
        assert np.array_equal(got.cpu().numpy().view(np.uint32), want.view(np.uint32))
        assert gst == wst
        lin = vhx.linear_expand(th)
        assert lin.is_cuda
        assert np.array_equal(lin.cpu().numpy().view(np.uint32), vhx.linear_expand(h).view(np.uint32))


def test_an_out_in_the_hints_memory_on_the_gpu_is_refused_and_nothing_is_written():
    # The GPU call runs again from the hints when its edges outgrow the
    # workspace; by then an out in the hints' memory would have overwritten
    # them, so it is refused before anything runs.
    torch = torch_cuda()
    rng = np.random.default_rng(11)
    h = random_hints(rng, (2, 50, 70), 0.3)
    th = torch.from_numpy(h).cuda()
    with pytest.raises(ValueError, match="shares memory with hints"):
        vhx.graph_expand(th, radius=20.0, out=th)
    with pytest.raises(ValueError, match="shares memory with hints"):
        vhx.graph_expand(th, radius=20.0, out=th[1:])  # overlapping, not the same start
    assert np.array_equal(th.cpu().numpy().view(np.uint32), h.view(np.uint32))
    # Separate memory is fine.
    other = torch.empty_like(th)
    assert np.array_equal(vhx.graph_expand(th, radius=20.0, out=other).cpu().numpy(),
                          vhx.graph_expand(h, radius=20.0))


def test_pinned_host_arrays_on_the_cuda_backend_equal_the_cpu():
    # NumPy views of pin_memory() tensors are packed pinned memory: the CUDA
    # backend copies them straight to and from the GPU (no staging).
    torch = torch_cuda()
    rng = np.random.default_rng(11)
    h = random_hints(rng, (2, 75, 124), 0.03)
    img = rng.integers(0, 256, (2, 75, 124, 3), dtype=np.uint8)
    want = vhx.graph_expand(h, img, radius=12.0)
    th = torch.from_numpy(h).pin_memory()
    ti = torch.from_numpy(img).pin_memory()
    out = torch.full_like(th, -1.0).pin_memory()
    assert th.is_pinned() and ti.is_pinned() and out.is_pinned()
    got = vhx.graph_expand(th.numpy(), ti.numpy(), radius=12.0, out=out.numpy(), backend="cuda")
    assert got.ctypes.data == out.data_ptr()
    assert np.array_equal(out.numpy().view(np.uint32), want.view(np.uint32))
    lin = torch.full_like(th, -1.0).pin_memory()
    vhx.linear_expand(th.numpy(), out=lin.numpy(), backend="cuda")
    assert np.array_equal(lin.numpy().view(np.uint32), vhx.linear_expand(h).view(np.uint32))


def test_work_queued_on_a_side_stream_is_ordered_on_it():
    torch = torch_cuda()
    rng = np.random.default_rng(9)
    h = random_hints(rng, (1, 200, 300), 0.03)
    want = vhx.graph_expand(h, radius=12.0)
    src = torch.from_numpy(h).cuda()
    side = torch.cuda.Stream()
    with torch.cuda.stream(side):
        dst = torch.zeros_like(src)
        torch.cuda._sleep(20_000_000)  # the copy below lands late, on the side stream
        dst.copy_(src)
        got = vhx.graph_expand(dst, radius=12.0)  # the current stream: `side`
    side.synchronize()
    assert np.array_equal(got.cpu().numpy(), want)
    # An explicit stream= works the same.
    got2 = vhx.linear_expand(dst, stream=side)
    side.synchronize()
    assert np.array_equal(got2.cpu().numpy(), vhx.linear_expand(h))


def test_psmnet_sized_gsm_modulation_equals_the_cpu_and_the_formula():
    torch = torch_cuda()
    # PSMNet's quarter-resolution volume for a 256x512 crop: [1][64][48][64][128].
    g = torch.Generator(device="cuda").manual_seed(0)
    vol = torch.rand((1, 64, 48, 64, 128), device="cuda", generator=g)
    hints = torch.zeros((1, 64, 128), device="cuda")
    mask = torch.rand((1, 64, 128), device="cuda", generator=g) < 0.05
    hints[mask] = torch.rand(int(mask.sum()), device="cuda", generator=g) * 47
    got = vhx.gsm_modulate(vol, hints, k=10.0, c=1.0)
    # The documented contract (vhx/guidance.h): CUDA equals vhx's CPU operator
    # within 8 ulps, 2^-20 of the larger magnitude, taken as at least 2^-100.
    cpu = vhx.gsm_modulate(vol.cpu().numpy(), hints.cpu().numpy(), k=10.0, c=1.0)
    g64, c64 = got.double().cpu().numpy(), cpu.astype(np.float64)
    scale = np.maximum(np.maximum(np.abs(g64), np.abs(c64)), 2.0 ** -100)
    assert np.all(np.abs(g64 - c64) <= scale * 2.0 ** -20)
    # Against the formula in float64: float32 evaluation rounds the exponent
    # x = (d - h)^2 / (2 c^2), which moves exp(-x) by about x * 2^-23 relative,
    # so the bound grows with x (below 1e-30 the error is compared absolutely).
    d = torch.arange(48, device="cuda", dtype=torch.float64).view(1, 1, 48, 1, 1)
    h = hints.double()[:, None, None]
    v = (h > 0).double()
    x = v * (d - h) ** 2 / 2.0
    want = (1 - v + v * 10.0 * torch.exp(-x)) * vol.double()
    err = (got.double() - want).abs()
    bound = (want.abs() * (x + 8.0) * 2.0 ** -22).clamp_min(1e-30)
    assert bool((err <= bound).all()), (err / bound).max().item()
    inplace = vhx.gsm_modulate(vol, hints, out=vol)
    assert inplace.data_ptr() == vol.data_ptr()


def test_cupy_arrays_when_cupy_is_there():
    try:
        import cupy
    except ImportError:
        pytest.skip("CuPy is not installed")
    if not vhx.cuda_available():
        pytest.skip("this vhx build has no usable CUDA backend")
    rng = np.random.default_rng(4)
    h = random_hints(rng, (50, 70), 0.05)
    got = vhx.graph_expand(cupy.asarray(h))
    assert isinstance(got, cupy.ndarray)
    assert np.array_equal(cupy.asnumpy(got), vhx.graph_expand(h))
