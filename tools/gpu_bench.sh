#!/usr/bin/env bash
# One-command GPU benchmark for a machine with a real GPU (Vulkan driver installed):
# all-pairs distances on generated creatures of 5k, 20k and 50k vertices with the GPU engine,
# beside the CPU FIM in the same run (all pairs up to CPU_ROWS vertices, else CPU_ROWS sample
# rows, extrapolated), printing the adapter, wall times, pairs/s and GPU–CPU agreement on the
# sampled rows. The 50k matrix (10 GB) is never held: rows stream through and are checked.
#
#   tools/gpu_bench.sh [SIZES] [CPU_ROWS]      (defaults: 5000,20000,50000 and 2000)
#
# ISOSCOPE_GPU_MEMORY_MIB (default here 24576) is the device memory a batch may use; wgpu does
# not report device memory, so set it to what the GPU has to spare.
set -euo pipefail
cd "$(dirname "$0")/.."
sizes="${1:-5000,20000,50000}"
rows="${2:-2000}"
export ISOSCOPE_GPU_MEMORY_MIB="${ISOSCOPE_GPU_MEMORY_MIB:-24576}"
if [ -z "${XDG_RUNTIME_DIR:-}" ]; then
  XDG_RUNTIME_DIR="$(mktemp -d)"; chmod 0700 "$XDG_RUNTIME_DIR"; export XDG_RUNTIME_DIR
fi
command -v vulkaninfo >/dev/null && vulkaninfo --summary 2>/dev/null | grep -E "deviceName|driverName" || true
cargo bench --locked -p isoscope-gpu --bench gpu -- "$sizes" "$rows"
