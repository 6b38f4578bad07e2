// `punos bake --gltf` against Khronos' glTF-Validator (npm `gltf-validator`): the material,
// its geometry and its maps, with 0 errors and 0 warnings, for the shipped weave and for a
// twill baked with DirectX normals and several repeats.

import { test } from "node:test";
import assert from "node:assert/strict";
import { spawnSync } from "node:child_process";
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import validator from "gltf-validator";
import { SHIPPED } from "./harness.mjs";

const BIN = process.env.PUNOS_BIN;

function bake(args) {
  const out = mkdtempSync(join(tmpdir(), "punos-bake-"));
  const run = spawnSync(BIN, ["bake", "--out", out, "--gltf", ...args], { encoding: "utf8" });
  assert.equal(run.status, 0, run.stdout + run.stderr);
  return out;
}

async function validate(dir) {
  const file = join(dir, "material.gltf");
  return validator.validateBytes(new Uint8Array(readFileSync(file)), {
    uri: "material.gltf",
    externalResourceFunction: (uri) => Promise.resolve(new Uint8Array(readFileSync(join(dir, decodeURIComponent(uri))))),
  });
}

for (const [name, args] of [
  ["the shipped weave", ["--size", "256"]],
  ["a twill, DirectX normals, 3 repeats", ["--size", "256", "--repeats", "3", "--normal", "dx",
    "--shader", join(dirname(SHIPPED), "patterns/twill_2_2.wgsl")]],
]) {
  test(`glTF-Validator passes the baked material of ${name}`, async () => {
    const dir = bake(args);
    try {
      const report = await validate(dir);
      const issues = report.issues;
      const listed = JSON.stringify(issues.messages.filter((m) => m.severity <= 1), null, 1);
      assert.equal(issues.numErrors, 0, listed);
      assert.equal(issues.numWarnings, 0, listed);
      // The maps it names were read and are PNGs of the size asked for.
      const images = report.info.resources.filter((r) => r.pointer.startsWith("/images/"));
      assert.equal(images.length, 3, JSON.stringify(report.info.resources));
      for (const image of images) {
        assert.equal(image.mimeType, "image/png");
        assert.equal(image.image.width, 256);
      }
    } finally {
      rmSync(dir, { recursive: true, force: true });
    }
  });
}
