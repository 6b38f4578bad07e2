# The shader gate on every push: the shader compiles and meets the renderer's contract
# (`punos validate`), it still draws every golden within the SSIM floor, and the check view
# over the hard cases stays finite and in range (`punos check`). Findings are GitHub
# annotations on the line or golden they concern. No GPU: lavapipe, Mesa's software Vulkan
# driver, renders, as in `.ci/run`.
name: shader
on: [push, pull_request]
jobs:
  shader:
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - name: Software Vulkan driver (lavapipe)
        run: sudo apt-get update && sudo apt-get install -y --no-install-recommends mesa-vulkan-drivers
      - uses: dtolnay/rust-toolchain@stable
      - uses: Swatinem/rust-cache@v2
      - name: Validate the shader
        run: cargo run --quiet -- validate shaders/weave.wgsl --format github
      - name: Visual regression and numerics gate
        run: cargo run --quiet -- check --golden tests/golden --out check-out --format github
      - name: The other shipped weaves, each against its goldens
        run: |
          for weave in shaders/patterns/*.wgsl; do
            name=$(basename "$weave" .wgsl)
            cargo run --quiet -- validate "$weave" --format github
            cargo run --quiet -- check --golden "tests/golden/$name" --shader "$weave" --out "check-out/$name" --format github
          done
      - name: Heat maps of failed goldens
        if: failure()
        uses: actions/upload-artifact@v4
        with:
          name: check-out
          path: check-out/
