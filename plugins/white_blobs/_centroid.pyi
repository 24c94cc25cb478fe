import numpy as np

def measure_window(grey: np.ndarray, labels: np.ndarray, origin: tuple[int, int], label: int,
                   window: tuple[int, int, int, int], pad: int, image_background: float,
                   min_ring_pixels: int) -> tuple[float, float, float, float, float]:
    """(u, v, mass, background, aspect) of the pixels labelled `label` (see centroid.measure_blobs).

    grey : 2-D uint8, the image; labels : 2-D uint8 or int32, a labelling whose [0, 0] is the
    image pixel `origin` (x, y); window : (x0, y0, x1, y1), image pixels, inside both; pad : the
    support's dilation (window_margin_px - 1). Raises ValueError for other arrays or windows.
    """
