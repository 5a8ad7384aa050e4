"""The block-major tall file of the out-of-core static basis (oracle/fe/block_file.py)."""

import os

import numpy as np
import pytest

from oracle.fe.block_file import BlockFile


def test_columns_written_in_chunks_read_back_as_row_blocks_and_columns(tmp_path):
    rng = np.random.default_rng(3)
    A = rng.standard_normal((1003, 37))
    f = BlockFile(1003, 37, 250, directory=str(tmp_path))
    assert f.n_blocks == 5 and f.rows(4) == slice(1000, 1003)
    for j0 in range(0, 37, 8):  # chunks of 8, the last of 5
        f.write_columns(j0, A[:, j0:j0 + 8])
    for k in range(f.n_blocks):
        np.testing.assert_array_equal(f.read_block(k), A[f.rows(k)])
    np.testing.assert_array_equal(f.read_columns(5, 19), A[:, 5:19])
    # a block rewritten whole, then read by columns
    f.write_block(2, -A[f.rows(2)])
    B = A.copy()
    B[f.rows(2)] *= -1
    np.testing.assert_array_equal(f.read_columns(0, 37), B)
    # the file was unlinked at once: nothing is left in the directory
    assert os.listdir(tmp_path) == []
    f.close()


def test_shapes_that_do_not_fit_are_refused(tmp_path):
    f = BlockFile(10, 4, 3, directory=str(tmp_path))
    with pytest.raises(ValueError, match=r"columns 3:5 of shape \(10, 2\)"):
        f.write_columns(3, np.zeros((10, 2)))
    with pytest.raises(ValueError, match=r"block 3: expected shape \(1, 4\), got \(3, 4\)"):
        f.write_block(3, np.zeros((3, 4)))
    with pytest.raises(ValueError, match="need n, ncol, row_block >= 1"):
        BlockFile(0, 4, 3)
