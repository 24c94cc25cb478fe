"""white_blobs: labelled sub-pixel centroids of N white dots on a dark board (feature stage).

Modules: config (options), measure (image checks, thresholding, components, centroids),
windows (the same measurement in tracking windows), cue (the size/rotation cue, picking the dots
among other blobs), labelling (frame-to-frame tracking, re-acquiring hidden dots), extractor (the stage).
"""

from uvs_core import hookimpl

from .config import WhiteBlobsConfig
from .extractor import BlobReport, FrameReport, WhiteBlobs

__all__ = ["WhiteBlobs", "WhiteBlobsConfig", "BlobReport", "FrameReport"]


@hookimpl
def uvs_register_stages(register):
    register(WhiteBlobs)
