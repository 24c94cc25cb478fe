"""white_blobs: labelled sub-pixel centroids of N white dots on a dark board (feature stage).

Modules: config (options), measure (image checks, thresholding, components, centroids),
labelling (size/rotation cue and frame-to-frame tracking), extractor (the stage).
"""

from uvs_core import hookimpl

from .config import WhiteBlobsConfig
from .extractor import BlobReport, FrameReport, WhiteBlobs

__all__ = ["WhiteBlobs", "WhiteBlobsConfig", "BlobReport", "FrameReport"]


@hookimpl
def uvs_register_stages(register):
    register(WhiteBlobs)
