#!/usr/bin/env python3
"""The SVGP step's level-3 kernels (M = 512, B = 128, f64) through PyTorch's BLAS/LAPACK (MKL in
the x86 wheels), one thread, best of 30: the counterpart of tools/faer_avx512_check for the
library GPyTorch runs on. Prints one line per kernel with its GFLOP/s.

Run: tools/.venv/bin/python tools/mkl_kernels.py [--threads 1]
"""
import argparse
import time

import torch


def best(f, n=30):
    m = float("inf")
    for _ in range(n):
        t = time.perf_counter()
        f()
        m = min(m, time.perf_counter() - t)
    return m


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    n, b = 512, 128
    g = torch.Generator().manual_seed(0)
    x = torch.randn(n, n, dtype=torch.float64, generator=g)
    y = torch.randn(n, n, dtype=torch.float64, generator=g)
    k = torch.randn(n, b, dtype=torch.float64, generator=g)
    spd = x @ x.T + n * torch.eye(n, dtype=torch.float64)
    chol = torch.linalg.cholesky(spd)
    blas = "MKL" if torch.backends.mkl.is_available() else "BLAS"
    print(f"{blas} via torch {torch.__version__}, {torch.get_num_threads()} thread(s)")
    t = best(lambda: x @ y)
    print(f"gemm 512: {t * 1e3:.3f} ms, {2 * n**3 / t / 1e9:.1f} GFLOP/s")
    t = best(lambda: k @ k.T)
    print(f"gemm 512x128x512: {t * 1e3:.3f} ms, {2 * n * n * b / t / 1e9:.1f} GFLOP/s")
    t = best(lambda: torch.linalg.cholesky(spd))
    print(f"chol 512: {t * 1e3:.3f} ms, {n**3 / 3 / t / 1e9:.1f} GFLOP/s")
    t = best(lambda: torch.linalg.solve_triangular(chol, k, upper=False))
    print(f"trsm 512x128: {t * 1e3:.3f} ms, {n * n * b / t / 1e9:.1f} GFLOP/s")


if __name__ == "__main__":
    main()
