// The playground in headless Chromium against `punos serve`: the weave on WebGPU and on
// WebGL2, live reload from disk, a broken shader on disk, saving from the page's editor, and
// the page served as plain static files, the Bake button's download. Assertions are on pixels
// of the canvas.
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { createServer } from "node:http";
import { readFileSync, statSync } from "node:fs";
import { join } from "node:path";
import { BUNDLE, browser, open, serve, shaderStatus, shot, until, viewport, woven, sleep } from "./harness.mjs";
import { decodePng, difference, looksWoven, measure, meanRgb } from "./pixels.mjs";

/// The bytes of `name` in a zip whose entries are stored (uncompressed), by its local header.
function storedEntry(zip, name) {
  let at = 0;
  while ((at = zip.indexOf(Buffer.from("PK\x03\x04", "latin1"), at)) >= 0) {
    const size = zip.readUInt32LE(at + 18);
    const nameLength = zip.readUInt16LE(at + 26);
    const extra = zip.readUInt16LE(at + 28);
    const start = at + 30 + nameLength + extra;
    if (zip.toString("latin1", at + 30, at + 30 + nameLength) === name) return zip.subarray(start, start + size);
    at = start + size;
  }
  throw new Error(`${name} not in the zip`);
}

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

// Where the page keeps the editor's unsaved edits between visits (src/app/web_page.rs).
const UNSAVED_KEY = "punos.unsaved-edits";

for (const [name, query, expected] of [
  ["WebGPU", "", "webgpu"],
  ["WebGL2", "?backend=webgl", "webgl2"],
]) {
  test(`the weave renders on ${name}`, async () => {
    const { page, backend, firstFrameMs, wasm } = await open(chrome.context, server.url + query);
    console.log(`backend: ${backend}`);
    assert.equal(backend, expected);
    // The browser offers brotli and gzip; the server answers with one, at well under half.
    const raw = statSync(join(BUNDLE, "punos_bg.wasm")).size;
    assert.ok(wasm && ["br", "gzip"].includes(wasm.encoding), `wasm sent with encoding ${wasm?.encoding}`);
    assert.ok(wasm.bytes > 0 && wasm.bytes < 0.5 * raw, `wasm: ${wasm.bytes} bytes sent of ${raw}`);
    figures.push(`wasm over the wire on ${name}: ${wasm.bytes} bytes (${wasm.encoding}) of ${raw}`);
    const picture = await shot(page, `first-${backend}`);
    const m = measure(picture, viewport(picture));
    assert.ok(woven(picture), `not the weave: ${JSON.stringify(m)}`);
    figures.push(`time to first weave frame on ${name}: ${firstFrameMs} ms (headless Chromium, SwiftShader)`);
    await page.close();
  });
}

// The general filter asked for: its maps baked on the page (a fragment pass, read back
// between frames; supersampled until they are), then drawn as asked.
for (const [name, query] of [["WebGPU", ""], ["WebGL2", "&backend=webgl"]]) {
  test(`the general filter is baked and drawn on ${name}`, async () => {
    const { page, messages } = await open(chrome.context, server.url + "?effect=aa_mode=prefilter" + query);
    await page.waitForFunction(() => document.querySelector("#drawn-status")?.textContent === "drawn as asked",
      null, { timeout: 60000 });
    const filtered = await shot(page, `prefilter-${name}`);
    assert.ok(woven(filtered), `not the weave: ${JSON.stringify(measure(filtered, viewport(filtered)))}`);
    assert.ok(!messages.some((m) => /error/i.test(m)), messages.join("\n"));
    await page.close();
  });
}

// Band-limiting asked for (`?effect=aa_mode=bandlimit`): the page runs the GPU check that the
// loaded weave is the plain weave band-limiting is exact for (a fragment pass, read back
// between frames) and draws band-limited once it passes; the weave file edited, the check
// fails and the page draws the edit with the general filter (its maps baked by a fragment
// pass, read back between frames: supersampled until they are), and says so.
for (const [name, query] of [["WebGPU", ""], ["WebGL2", "&backend=webgl"]]) {
  test(`band-limiting is checked and drawn on ${name}`, async () => {
    const { page, messages } = await open(chrome.context, server.url + "?effect=aa_mode=bandlimit" + query);
    await page.waitForFunction(() => document.querySelector("#drawn-status")?.textContent === "drawn as asked",
      null, { timeout: 60000 });
    const limited = await shot(page, `bandlimit-${name}`);
    assert.ok(woven(limited), `not the weave: ${JSON.stringify(measure(limited, viewport(limited)))}`);
    assert.doesNotMatch(await shaderStatus(page), /error/i);
    assert.ok(!messages.some((m) => /error/i.test(m)), messages.join("\n"));
    const shipped = server.read();
    const shift = "sincos_cycles(t.x + warp_shift(e.x))";
    assert.ok(shipped.includes(shift));
    try {
      server.write(shipped.replace(shift, "sincos_cycles(t.x)"));
      await page.waitForFunction(
        () => /^asked bandlimit, drawn prefilter: the loaded pattern is not the plain weave[^;]*$/
          .test(document.querySelector("#drawn-status")?.textContent ?? ""),
        null, { timeout: 60000 });
      const { picture } = await until(page, (p) => changed(limited, p), "new pixels after the edit", 60000);
      assert.ok(woven(picture), `the edited weave: ${JSON.stringify(measure(picture, viewport(picture)))}`);
    } finally {
      server.write(shipped);
    }
    await page.waitForFunction(() => document.querySelector("#drawn-status")?.textContent === "drawn as asked",
      null, { timeout: 60000 });
    await page.close();
  });
}

// The App's controls, where egui lays them out in a 1100x720 page (egui ships its fonts, so
// this layout is the same on every machine).
const UI = {
  sphere: { x: 218, y: 12 },
  editorToggle: { x: 460, y: 12 },
  azimuthHandle: { x: 24, y: 61 },
  editorText: { x: 850, y: 300 },
  bake: { x: 630, y: 12 },
  screenshot: { x: 566, y: 12 },
  antiAliasing: { x: 55, y: 406 },
  prefilterOption: { x: 50, y: 502 },
};

test("moving a slider and switching the mesh change the picture", async () => {
  const { page } = await open(chrome.context, server.url);
  const start = await shot(page);
  await page.mouse.move(UI.azimuthHandle.x, UI.azimuthHandle.y);
  await page.mouse.down();
  await page.mouse.move(UI.azimuthHandle.x + 60, UI.azimuthHandle.y, { steps: 6 });
  await page.mouse.up();
  const { picture: lit } = await until(page, (p) => changed(start, p), "new pixels after the light slider moved", 60000);
  assert.ok(woven(lit));
  await page.mouse.click(UI.sphere.x, UI.sphere.y);
  const { picture: sphere } = await until(page, (p) => changed(lit, p), "new pixels after switching to the sphere", 60000);
  await shot(page, "sphere");
  assert.ok(woven(sphere), `the sphere shows the weave: ${JSON.stringify(measure(sphere, viewport(sphere)))}`);
  await page.close();
});

/// Opens the page's editor and types `text` at the end of the weave file.
async function typeAtTheEnd(page, text) {
  await page.mouse.click(UI.editorToggle.x, UI.editorToggle.y);
  await sleep(500);
  await page.mouse.click(UI.editorText.x, UI.editorText.y);
  await page.keyboard.press("Control+End");
  await page.keyboard.type(text);
}

test("a save from the page's editor writes the file on disk", async () => {
  const { page } = await open(chrome.context, server.url);
  const original = server.read();
  await typeAtTheEnd(page, "\n// saved from the page\n");
  await page.keyboard.press("Control+s");
  await shot(page, "editor");
  const deadline = Date.now() + 10000;
  while (!server.read().includes("// saved from the page") && Date.now() < deadline) await sleep(100);
  const saved = server.read();
  assert.ok(saved.includes("// saved from the page"), "the file on disk has the edit");
  assert.ok(saved.startsWith(original.trimEnd()), "and the rest of the text as it was");
  // Saved, the edit is no longer kept for the next visit.
  await page.waitForFunction((key) => localStorage.getItem(key) === null, UNSAVED_KEY, { timeout: 10000 });
  await page.close();
  server.write(original);
});

test("an edit left unsaved comes back after a reload, which the page asks about first", async () => {
  const { page } = await open(chrome.context, server.url);
  const shipped = server.read();
  // An edit the page can be seen to hold: a broken line, named in the status.
  await typeAtTheEnd(page, "\nlet kept = ;\n");
  const line = (shipped + "\nlet kept = ;").split("\n").length;
  const named = new RegExp(`weave\\.wgsl:${line}:\\d+: `);
  await page.waitForFunction(() => document.querySelector("#shader-status.error"), null, { timeout: 60000 });
  assert.match(await shaderStatus(page), named);
  await page.waitForFunction((key) => localStorage.getItem(key) !== null, UNSAVED_KEY, { timeout: 10000 });
  const asked = [];
  page.on("dialog", (d) => {
    asked.push(d.type());
    d.accept();
  });
  await page.reload();
  assert.deepEqual(asked, ["beforeunload"], "the page asks before it drops unsaved edits");
  await page.waitForFunction(() => document.querySelector("#shader-status.error"), null, { timeout: 120000 });
  assert.match(await shaderStatus(page), named, "the edit is back after the reload");
  assert.equal(server.read(), shipped, "nothing was saved");
  await page.evaluate((key) => localStorage.removeItem(key), UNSAVED_KEY);
  await page.close();
});

test("the page follows the renderer's library on disk, and names a broken line in it", async () => {
  const { page } = await open(chrome.context, server.url);
  const shipped = server.readLibrary("pattern.wgsl");
  const marker = "// The pattern interface:";
  assert.ok(shipped.includes(marker));
  const broken = shipped.replace(marker, "let broken = ;\n" + marker);
  const line = broken.split("\n").findIndex((l) => l.includes("let broken")) + 1;
  try {
    server.writeLibrary("pattern.wgsl", broken);
    await page.waitForFunction(() => document.querySelector("#shader-status.error"), null, { timeout: 60000 });
    const status = await shaderStatus(page);
    assert.match(status, new RegExp(`lib/pattern\\.wgsl:${line}:\\d+: `), status);
  } finally {
    server.writeLibrary("pattern.wgsl", shipped);
  }
  await page.waitForFunction(() => !document.querySelector("#shader-status.error"), null, { timeout: 60000 });
  assert.match(await shaderStatus(page), /shader ok/);
  await page.close();
});

test("the page follows the shader file on disk, and keeps the last good image on an error", async () => {
  const { page } = await open(chrome.context, server.url);
  const before = await shot(page);
  const shipped = server.read();

  // A different colour: the page must recompile and show it.
  const colour = "return select(params.weave.weft_color, params.weave.warp_color, warp);";
  const tinted = shipped.replace(colour, colour.replace(");", ").bgr;"));
  assert.notEqual(tinted, shipped);
  server.write(tinted);
  const { picture: after, ms } = await until(page, (p) => changed(before, p), "new pixels after the file changed", 60000);
  assert.ok(woven(after), "still the weave, in other colours");
  const [r0, , b0] = meanRgb(before, viewport(before));
  const [r1, , b1] = meanRgb(after, viewport(after));
  assert.ok(r0 > b0 && b1 > r1, `red and blue swapped: ${[r0, b0]} -> ${[r1, b1]}`);
  figures.push(`disk change to new pixels: ${ms} ms`);

  // A broken shader: the page names line and column, and the last good picture stays.
  const broken = tinted.replace("let r = params.weave.r;", "let r = params.weave.r - ;");
  const line = broken.split("\n").findIndex((l) => l.includes("r - ;")) + 1;
  server.write(broken);
  await page.waitForFunction(() => document.querySelector("#shader-status.error"), null, { timeout: 60000 });
  const status = await shaderStatus(page);
  assert.match(status, new RegExp(`weave\\.wgsl:${line}:\\d+: `), status);
  await sleep(500);
  // The error panel may shrink the viewport, so the framing can move: what must stay is the
  // last good shader's picture, the blue-tinted weave.
  const kept = await shot(page, "broken-kept");
  const [r2, , b2] = meanRgb(kept, viewport(kept));
  assert.ok(woven(kept) && b2 > r2, `the last good image stays: ${JSON.stringify(measure(kept, viewport(kept)))}`);

  // Fixed again: back to ok.
  server.write(shipped);
  await page.waitForFunction(() => !document.querySelector("#shader-status.error"), null, { timeout: 60000 });
  await until(page, (p) => {
    const [r, , b] = meanRgb(p, viewport(p));
    return woven(p) && r > b;
  }, "the original colours back", 60000);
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

// A mesh file chosen in the page's picker (the sample basket) draws on both backends; a broken
// one is refused with its name and the basket keeps drawing.
const SAMPLE_MESH = new URL("../../assets/meshes/basket.glb", import.meta.url).pathname;
const meshStatus = (page) => page.locator("#mesh-status").textContent();
for (const [name, query] of [["WebGPU", ""], ["WebGL2", "?backend=webgl"]]) {
  test(`a mesh file opened on the page draws on ${name}`, async () => {
    const { page, messages } = await open(chrome.context, server.url + query);
    const start = await shot(page);
    await page.setInputFiles("#mesh-file", SAMPLE_MESH);
    const statusShows = (pattern, timeout) => page.waitForFunction(
      (source) => new RegExp(source).test(document.getElementById("mesh-status").textContent),
      pattern.source, { timeout },
    ).catch((e) => { throw new Error(`${e.message}\n${messages.join("\n")}`); });
    await statusShows(/basket\.glb \(5312 triangles\)/, 30000);
    const { picture } = await until(page, (p) => changed(start, p), "new pixels after opening the mesh", 60000);
    await shot(page, `mesh-${name}`);
    const m = measure(picture, viewport(picture));
    assert.ok(m.std > 8 && m.white < 0.5, `the basket: ${JSON.stringify(m)}`);
    await page.setInputFiles("#mesh-file", {
      name: "broken.glb", mimeType: "model/gltf-binary", buffer: Buffer.from("glTF\x02\x00\x00\x00garbage"),
    });
    await statusShows(/broken\.glb/, 60000);
    const status = await meshStatus(page);
    assert.match(status, /^mesh: basket\.glb \(5312 triangles\)/, status);
    assert.match(status, /not a valid glTF.*the mesh that draws stays/, status);
    await page.close();
  });
}

// The Bake button bakes the weave's maps on the page's GPU, tile by tile between frames
// (no blocking read-back in a browser), and downloads them as one zip: on both backends.
for (const [name, query] of [["WebGPU", ""], ["WebGL2", "?backend=webgl"]]) {
  test(`the Bake button downloads the map set on ${name}`, async () => {
    const { page, messages } = await open(chrome.context, server.url + query);
    const download = page.waitForEvent("download", { timeout: 120000 });
    await page.mouse.click(UI.bake.x, UI.bake.y);
    const file = await download;
    assert.equal(file.suggestedFilename(), "punos-maps.zip");
    const zip = readFileSync(await file.path());
    assert.equal(zip.subarray(0, 4).toString("latin1"), "PK\x03\x04");
    const text = zip.toString("latin1");
    for (const map of ["basecolor.png", "normal_gl.png", "height.png", "roughness.png", "occlusion.png", "orm.png", "material.gltf", "geometry.bin"]) {
      assert.ok(text.includes(map), `${map} not in the zip`);
    }
    // Stored PNGs: the first map's header and the size it was baked at (1024, the panel's default).
    const png = zip.indexOf(Buffer.from("\x89PNG", "latin1"));
    assert.ok(png > 0, "no PNG in the zip");
    assert.equal(zip.readUInt32BE(png + 16), 1024);
    // What the GPU wrote and the page read back: the ORM's roughness where the weave is
    // smooth inside a texel is the shininess's own, (2 / (48 + 2))^(1/4) = 0.447, its
    // occlusion none; the base colour shows the two yarns.
    const orm = decodePng(storedEntry(zip, "orm.png"));
    const green = [];
    for (let i = 1; i < orm.rgb.length; i += 3) green.push(orm.rgb[i]);
    green.sort((a, b) => a - b);
    const median = green[green.length >> 1] / 255;
    assert.ok(Math.abs(median - 0.447) < 0.01, `roughness ${median}`);
    assert.ok(orm.rgb[0] === 255, `occlusion ${orm.rgb[0]}`);
    const base = measure(decodePng(storedEntry(zip, "basecolor.png")));
    assert.ok(base.mean > 60 && base.std > 2, `base colour ${JSON.stringify(base)}`);
    assert.ok(!messages.some((m) => /error|panicked/i.test(m)), messages.join("\n"));
    await page.close();
  });
}

// The Screenshot button on the page: the picture read back between frames (a browser cannot
// wait for the GPU) and downloaded as a PNG that carries its scene, on both backends.
for (const [name, query] of [["WebGPU", ""], ["WebGL2", "?backend=webgl"]]) {
  test(`the Screenshot button downloads the picture with its scene on ${name}`, async () => {
    const { page, messages } = await open(chrome.context, server.url + query);
    // The viewport as the page first showed the scene: the status lines below it may have
    // taken a line or two of its height since.
    const [, , w, h] = (await page.locator("#punos").getAttribute("data-viewport")).split(",").map(Number);
    const download = page.waitForEvent("download", { timeout: 120000 });
    await page.mouse.click(UI.screenshot.x, UI.screenshot.y);
    const file = await download;
    assert.match(file.suggestedFilename(), /^punos-\d+\.png$/);
    const png = readFileSync(await file.path());
    const picture = decodePng(png);
    // At the viewport's size (the Screenshot section's default), the weave across it.
    assert.equal(picture.width, w);
    assert.ok(picture.height <= h && picture.height >= h - 40, `${picture.height} against ${h}`);
    const centre = { x: Math.round(w * 0.3), y: Math.round(picture.height * 0.35), w: Math.round(w * 0.4), h: Math.round(picture.height * 0.3) };
    assert.ok(looksWoven(measure(picture, centre)), `the weave: ${JSON.stringify(measure(picture, centre))}`);
    const scene = png.toString("latin1").indexOf("punos:scene");
    assert.ok(scene > 0, "the PNG carries its scene");
    assert.ok(!messages.some((m) => /error|panicked/i.test(m)), messages.join("\n"));
    await page.close();
  });
}

// A browser builds a pipeline in the frame that makes it, holding the page meanwhile
// (seconds on a software GPU): the status says so a frame before, and then what is drawn.
test("the status says a new effect set's program is being built before the page waits for it", async () => {
  const { page } = await open(chrome.context, server.url + "?backend=webgl");
  await page.evaluate(() => {
    window.punosStatuses = [];
    const status = document.querySelector("#drawn-status");
    new MutationObserver(() => window.punosStatuses.push(status.textContent)).observe(status, {
      childList: true,
      characterData: true,
      subtree: true,
    });
  });
  await page.mouse.click(UI.antiAliasing.x, UI.antiAliasing.y);
  await sleep(500);
  await page.mouse.click(UI.prefilterOption.x, UI.prefilterOption.y);
  await page.waitForFunction(
    () => window.punosStatuses.length > 0 && window.punosStatuses.at(-1) === "drawn as asked",
    null,
    { timeout: 120000 },
  );
  const seen = await page.evaluate(() => window.punosStatuses);
  const building = seen.findIndex((s) => s.startsWith("building the program of these effects"));
  assert.ok(building >= 0 && building < seen.length - 1, seen.join("\n"));
  await page.close();
});
