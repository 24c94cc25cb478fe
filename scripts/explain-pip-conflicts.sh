#!/usr/bin/env bash
# Filters pip's stderr (stdin to stdout): pip's check after an install names sapien's missing
# opencv-python, which install.sh leaves out on purpose; that conflict becomes one line saying
# so; pip's heading above the conflicts is printed before any other line that follows it.
awk '
  /^ERROR: pip.s dependency resolver does not currently take into account/ { heading = $0; next }
  /^sapien [^ ]+ requires opencv-python(,|[<>=!~ ])/ {
    print "install.sh: pip reports that sapien requires opencv-python: expected. uvs uses opencv-python-headless" \
          " (the same cv2 module without GUI libraries) and installs sapien with --no-deps, so that one cv2 is installed."
    next
  }
  heading != "" { print heading; heading = "" }
  { print }
'
