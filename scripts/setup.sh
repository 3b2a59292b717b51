#!/usr/bin/env bash
# Installs libtorch 2.13.0 (for tch 0.26) for a build with the `tch` feature — the libtorch backend
# (`backend: tch`) and the gradient-oracle tests; scripts/test.sh calls it. The default build
# (scripts/main-job.sh) needs none of this. Taken from the PyPI `torch==2.13.0` wheel without its
# multi-GB CUDA packages. Idempotent: a second run is a no-op.
#
# Where: $LIBTORCH if set (CI points it at a cache outside the clone), else <repo>/.libtorch (git-ignored).
# Why not download.pytorch.org: only the package registries are reachable here (see docs/libtorch.md).
set -euo pipefail

TORCH_VERSION=2.13.0
CUDA_RUNTIME_VERSION=13.0.96
CUDA_CUPTI_VERSION=13.0.85

repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
dest=${LIBTORCH:-$repo/.libtorch}
stamp="$dest/.mwm-pipe-installed-$TORCH_VERSION"

if [ -f "$stamp" ]; then
  echo "libtorch $TORCH_VERSION already installed in $dest"
  exit 0
fi

for tool in python3 unzip g++; do
  command -v "$tool" >/dev/null || missing="${missing:-} $tool"
done
if [ -n "${missing:-}" ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq && apt-get install -y -qq unzip g++ python3-pip >/dev/null
  else
    echo "error: missing tools:$missing — install them (e.g. apt-get install unzip g++) and rerun" >&2
    exit 1
  fi
fi

work=$(mktemp -d "${TMPDIR:-/tmp}/mwm-libtorch.XXXXXX")
trap 'rm -rf "$work"' EXIT

echo "downloading torch==$TORCH_VERSION and the two small CUDA runtime wheels from PyPI …"
python3 -m pip download --quiet --no-deps --only-binary=:all: --dest "$work" \
  "torch==$TORCH_VERSION" "nvidia-cuda-runtime==$CUDA_RUNTIME_VERSION" "nvidia-cuda-cupti==$CUDA_CUPTI_VERSION"

stage="$dest.partial"
rm -rf "$stage"
mkdir -p "$stage/lib" "$stage/include"

torch_whl=$(ls "$work"/torch-"$TORCH_VERSION"-*.whl)
unzip -q "$torch_whl" 'torch/include/*' 'torch/lib/libc10.so' 'torch/lib/libtorch_cpu.so' 'torch/lib/libgomp*' -d "$work/torch"
cp -r "$work/torch/torch/include/." "$stage/include/"
cp "$work/torch/torch/lib/libc10.so" "$work/torch/torch/lib/libtorch_cpu.so" "$stage/lib/"
cp "$work"/torch/torch/lib/libgomp* "$stage/lib/"
[ -e "$stage/lib/libgomp.so.1" ] || ln -s "$(cd "$stage/lib" && ls libgomp* | head -n1)" "$stage/lib/libgomp.so.1"
strip --strip-unneeded "$stage/lib/libtorch_cpu.so" 2>/dev/null || true
# libtorch.so in the CUDA wheel is a shim over libtorch_cuda.so; on CPU the CPU library is all tch needs.
ln -s libtorch_cpu.so "$stage/lib/libtorch.so"

for whl in "$work"/nvidia_cuda_runtime-*.whl "$work"/nvidia_cuda_cupti-*.whl; do
  unzip -q -o "$whl" -d "$work/nv"
done
find "$work/nv" \( -name 'libcudart.so.13*' -o -name 'libcupti.so.13*' \) -exec cp {} "$stage/lib/" \;

echo "$TORCH_VERSION" > "$stage/build-version"
if ldd "$stage/lib/libtorch_cpu.so" | grep -q 'not found'; then
  ldd "$stage/lib/libtorch_cpu.so" | grep 'not found' >&2
  echo "error: libtorch_cpu.so has unresolved libraries (see above)" >&2
  exit 1
fi

rm -rf "$dest"
mv "$stage" "$dest"
touch "$stamp"
echo "libtorch $TORCH_VERSION installed in $dest ($(du -sh "$dest" | cut -f1))"
