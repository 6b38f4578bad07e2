// The playground in headless Chromium against `punos serve`: the weave on WebGPU and on
// WebGL2, live reload from disk, a broken shader on disk, saving from the page's editor, and
// the page served as plain static files. Assertions are on pixels of the canvas.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { createServer } from "node:http";
import { readFileSync } from "node:fs";
import { join } from "node:path";
import { BUNDLE, browser, open, serve, shaderStatus, shot, until, viewport, woven, sleep } from "./harness.mjs";
import { difference, measure } from "./pixels.mjs";

let server, chrome;
const figures = [];

before(async () => {
  server = await serve();
  chrome = await browser();
});

after(async () => {
  await chrome?.close();
  server?.stop();
  for (const f of figures) console.log(f);
});

const changed = (a, b) => difference(a, b, viewport(a)) > 2;

for (const [name, query, expected] of [
  ["WebGPU", "", "webgpu"],
  ["WebGL2", "?backend=webgl", "webgl2"],
]) {
  test(`the weave renders on ${name}`, async () => {
    const { page, backend, firstFrameMs } = await open(chrome.context, server.url + query);
    console.log(`backend: ${backend}`);
    assert.equal(backend, expected);
    const picture = await shot(page);
    const m = measure(picture, viewport(picture));
    assert.ok(woven(picture), `not the weave: ${JSON.stringify(m)}`);
    figures.push(`time to first weave frame on ${name}: ${firstFrameMs} ms (headless Chromium, SwiftShader)`);
    await page.close();
  });
}

test("the page follows the shader file on disk, and keeps the last good image on an error", async () => {
  const { page } = await open(chrome.context, server.url);
  const before = await shot(page);
  const shipped = server.read();

  // A different colour: the page must recompile and show it.
  const tinted = shipped.replace("return vec4<f32>(colour, 1.0);", "return vec4<f32>(colour.bgr, 1.0);");
  assert.notEqual(tinted, shipped);
  server.write(tinted);
  const { picture: after, ms } = await until(page, (p) => changed(before, p), "new pixels after the file changed", 10000);
  assert.ok(woven(after), "still the weave, in other colours");
  figures.push(`disk change to new pixels: ${ms} ms`);

  // A broken shader: the page names line and column, and the last good picture stays.
  const broken = tinted.replace("let x_lo = x - x_hi;", "let x_lo = x - ;");
  const line = broken.split("\n").findIndex((l) => l.includes("x - ;")) + 1;
  server.write(broken);
  await page.waitForFunction(() => document.querySelector("#shader-status.error"), null, { timeout: 10000 });
  const status = await shaderStatus(page);
  assert.match(status, new RegExp(`weave\\.wgsl:${line}:\\d+: `), status);
  await sleep(500);
  const kept = await shot(page);
  assert.ok(!changed(after, kept), "the last good image stays");

  // Fixed again: back to ok.
  server.write(shipped);
  await page.waitForFunction(() => !document.querySelector("#shader-status.error"), null, { timeout: 10000 });
  await until(page, (p) => !changed(before, p), "the original picture back", 10000);
  await page.close();
});

test("served as plain static files, the page runs the built-in shader", async () => {
  // A plain file server: no /shader, no /events.
  const files = createServer((req, res) => {
    const name = req.url === "/" ? "index.html" : req.url.slice(1).split("?")[0];
    if (!/^[\w.-]+$/.test(name)) return res.writeHead(404).end();
    try {
      const body = readFileSync(join(BUNDLE, name));
      const type = { html: "text/html", js: "text/javascript", wasm: "application/wasm" }[name.split(".").pop()];
      res.writeHead(200, { "Content-Type": type ?? "application/octet-stream" }).end(body);
    } catch {
      res.writeHead(404).end();
    }
  });
  await new Promise((r) => files.listen(0, "127.0.0.1", r));
  try {
    const { page } = await open(chrome.context, `http://127.0.0.1:${files.address().port}/`);
    assert.match(await page.locator("#source").textContent(), /built-in/);
    await page.close();
  } finally {
    files.close();
  }
});
