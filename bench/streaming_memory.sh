#!/usr/bin/env bash
# Streaming eigenspace fit from disk: peak memory (max RSS) and time for a dataset folder, e.g.
# 10,000 frames of 640×480 (made by bench/make_stream_dataset.py).  usage: streaming_memory.sh BUILD DATASET
set -euo pipefail
/usr/bin/time -v "$1/eigenskill" -q train --data "$2" --streaming --components 8 --controller linear \
  --out /tmp/eigenskill_streaming.esk 2>&1 | grep -E "Maximum resident|Elapsed|trained|eigenspace"
