"""Calibration boards (docs/formats.md "Overhead camera"): the board file, its points, and detection.

Board frame: origin at the board's first inner corner (chessboard) or at the outer corner of the
squares (ChArUco, as OpenCV defines it), x along the rows, y down the columns, z into the board; mm.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from ..errors import DataError
from ..io import schema as S
from ..io.atomic import read_json

BOARD_TYPES = ("chessboard", "charuco")


@dataclass
class Board:
    """A calibration board. chessboard: `inner_corners` (columns, rows); charuco: `squares` (columns, rows)."""

    type: str
    square_mm: float
    inner_corners: tuple[int, int] | None = None
    squares: tuple[int, int] | None = None
    marker_mm: float | None = None
    dictionary: str | None = None

    def to_json(self) -> dict:
        if self.type == "chessboard":
            return {"type": "chessboard", "inner_corners": list(self.inner_corners), "square_mm": self.square_mm}
        return {"type": "charuco", "squares": list(self.squares), "square_mm": self.square_mm,
                "marker_mm": self.marker_mm, "dictionary": self.dictionary}

    @property
    def squares_size(self) -> tuple[int, int]:
        """(columns, rows) of squares."""
        if self.type == "chessboard":
            return self.inner_corners[0] + 1, self.inner_corners[1] + 1
        return self.squares

    def corner_points(self) -> np.ndarray:
        """Every inner corner's board coordinates (N, 3), mm, in detection order / ChArUco id order."""
        if self.type == "chessboard":
            c, r = self.inner_corners
            g = np.mgrid[0:c, 0:r].T.reshape(-1, 2) * self.square_mm
            return np.column_stack([g, np.zeros(len(g))]).astype(float)
        return np.asarray(self.charuco().getChessboardCorners(), float).reshape(-1, 3)

    def charuco(self):
        d = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        return cv2.aruco.CharucoBoard(tuple(self.squares), float(self.square_mm), float(self.marker_mm), d)


def board_from_dict(d, path: str | Path | None = None) -> Board:
    """Validate a board file's contents (DataError naming `path` when it is wrong)."""
    if not isinstance(d, dict):
        raise DataError(path, "board file must be a JSON object")
    kind = d.get("type")
    if kind not in BOARD_TYPES:
        raise DataError(path, f"board type {kind!r} unknown, expected one of {', '.join(BOARD_TYPES)}")
    try:
        square = float(d["square_mm"])
        if not square > 0:
            raise ValueError("square_mm must be positive")
        if kind == "chessboard":
            ic = tuple(int(x) for x in d["inner_corners"])
            if len(ic) != 2 or min(ic) < 2:
                raise ValueError("inner_corners must be two integers >= 2")
            return Board("chessboard", square, inner_corners=ic)
        sq = tuple(int(x) for x in d["squares"])
        if len(sq) != 2 or min(sq) < 2:
            raise ValueError("squares must be two integers >= 2")
        marker = float(d["marker_mm"])
        if not 0 < marker < square:
            raise ValueError("marker_mm must be positive and smaller than square_mm")
        name = str(d.get("dictionary", "DICT_6X6_250"))
        if not name.startswith("DICT_") or not hasattr(cv2.aruco, name):
            raise ValueError(f"unknown ArUco dictionary {name!r}")
        b = Board("charuco", square, squares=sq, marker_mm=marker, dictionary=name)
        n_markers = (sq[0] * sq[1]) // 2
        if cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, name)).bytesList.shape[0] < n_markers:
            raise ValueError(f"dictionary {name} has fewer than the {n_markers} markers the board needs")
        return b
    except (KeyError, TypeError, ValueError) as e:
        msg = f"missing key {e}" if isinstance(e, KeyError) else str(e)
        raise DataError(path, f"bad board file: {msg}") from None


# Types and ranges of a board file (the validation layer, io/schema.py): counts of squares or inner
# corners, lengths in mm.
BOARD_SCHEMA = S.obj({"type": {"enum": ["chessboard", "charuco"]}, "square_mm": S.number(0, 1e4, exclusive_min=True)},
                     {"inner_corners": S.point(2, 1000), "squares": S.point(2, 1000),
                      "marker_mm": S.number(0, 1e4, exclusive_min=True), "dictionary": S.NAME})


def load_board(path: str | Path) -> Board:
    d = read_json(path)
    S.validate(d, BOARD_SCHEMA, path)
    return board_from_dict(d, path)


@dataclass
class Detection:
    """A board found in one image: board points (N, 3) mm and their pixels (N, 2)."""

    object_points: np.ndarray
    image_points: np.ndarray
    ids: np.ndarray | None = None


MIN_CHARUCO_CORNERS = 6


def detect(board: Board, gray: np.ndarray, camera: tuple[np.ndarray, np.ndarray] | None = None) -> Detection | None:
    """Find the board in an 8-bit grey image; None when it is not there (or too little of it is).

    `camera` (K, standard-model distortion) lets the ChArUco detector place its corner guesses
    through the lens instead of through a plain homography, which matters on wide-angle lenses.
    """
    # A board's squares need a few pixels each to be seen at all, and OpenCV's detectors assert (rather
    # than fail) on images smaller than their filter windows: such an image shows no board.
    squares = board.inner_corners if board.type == "chessboard" else board.squares
    if min(gray.shape[:2]) < max(16, 2 * (min(squares) + 1)):
        return None
    if board.type == "chessboard":
        return _detect_chessboard(board, gray)
    return _detect_charuco(board, gray, camera)


def _detect_chessboard(board: Board, gray: np.ndarray) -> Detection | None:
    size = tuple(board.inner_corners)
    pts = None
    # The classic detector plus cornerSubPix is the more precise of the two on sharp boards; the
    # sector-based one (SB) finds boards the classic one misses (blur, strong distortion).
    ok, corners = cv2.findChessboardCorners(gray, size, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
    if ok:
        win = _subpix_window(corners.reshape(-1, 2), size)
        crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
        pts = cv2.cornerSubPix(gray, corners.astype(np.float32), (win, win), (-1, -1), crit).reshape(-1, 2)
    else:
        ok, corners = cv2.findChessboardCornersSB(gray, size, flags=cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
                                                  | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if ok:
            pts = corners.reshape(-1, 2)
    if pts is None:
        return None
    return Detection(board.corner_points(), pts.astype(float))


def _subpix_window(pts: np.ndarray, size: tuple[int, int]) -> int:
    """Half-window for cornerSubPix: under half the smallest corner spacing, so it sees one corner."""
    g = pts.reshape(size[1], size[0], 2)
    dx = np.linalg.norm(np.diff(g, axis=1), axis=2).min()
    dy = np.linalg.norm(np.diff(g, axis=0), axis=2).min()
    return int(np.clip(0.4 * min(dx, dy), 2, 11))


def _detect_charuco(board: Board, gray: np.ndarray, camera=None) -> Detection | None:
    cb = board.charuco()
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    cp = cv2.aruco.CharucoParameters()
    if camera is not None:
        cp.cameraMatrix = np.asarray(camera[0], float)
        cp.distCoeffs = np.asarray(camera[1], float).reshape(1, -1)
    det = cv2.aruco.CharucoDetector(cb, cp, params)
    cc, ci, _, _ = det.detectBoard(gray)
    if cc is None or ci is None or len(cc) < MIN_CHARUCO_CORNERS:
        return None
    obj, img = cb.matchImagePoints(cc, ci)
    obj = np.asarray(obj, float).reshape(-1, 3)
    img = np.asarray(img, float).reshape(-1, 2)
    # A row of corners on one line does not constrain a homography: such a view is not usable.
    if _collinear(obj[:, :2]):
        return None
    return Detection(obj, img, np.asarray(ci).ravel())


def _collinear(p: np.ndarray) -> bool:
    q = p - p.mean(axis=0)
    s = np.linalg.svd(q, compute_uv=False)
    return s[0] < 1e-9 or s[1] / s[0] < 1e-3
