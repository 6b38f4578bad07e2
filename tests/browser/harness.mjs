// Shared set-up for the browser tests: `punos serve` on a private copy of the shader, headless
// Chromium with a software WebGPU/WebGL2 stack, and screenshots of the page's canvas.
import { spawn } from "node:child_process";
import { cpSync, mkdtempSync, readFileSync, rmSync, writeFileSync, renameSync } from "node:fs";
import { tmpdir } from "node:os";
import { dirname, join } from "node:path";
import { chromium } from "playwright-core";
import { decodePng, measure, looksWoven } from "./pixels.mjs";

export const BIN = process.env.PUNOS_BIN;
export const BUNDLE = process.env.PUNOS_BUNDLE;
export const SHIPPED = process.env.PUNOS_SHADER;
if (!BIN || !BUNDLE || !SHIPPED) {
  throw new Error("set PUNOS_BIN, PUNOS_BUNDLE and PUNOS_SHADER (cargo xtask test does)");
}

// Without every one of these, headless Chromium without a GPU leaves a WebGPU canvas white.
const GPU_FLAGS = [
  "--enable-unsafe-webgpu",
  "--enable-unsafe-swiftshader",
  "--use-angle=swiftshader",
  "--enable-features=Vulkan",
  "--use-vulkan=swiftshader",
];
const QUIET_FLAGS = [
  "--headless=new",
  "--no-sandbox",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  "--disable-quic",
];

/// `punos serve --port 0` on a fresh copy of the shipped shader; resolves once it listens.
export async function serve() {
  const dir = mkdtempSync(join(tmpdir(), "punos-browser-"));
  const shader = join(dir, "weave.wgsl");
  writeFileSync(shader, readFileSync(SHIPPED));
  // The renderer's library beside it, as in a checkout: the server serves it, the page follows it.
  cpSync(join(dirname(SHIPPED), "lib"), join(dir, "lib"), { recursive: true });
  const child = spawn(BIN, ["serve", "--port", "0", "--shader", shader, "--bundle", BUNDLE], {
    stdio: ["ignore", "pipe", "inherit"],
  });
  const url = await new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error(`punos serve printed no URL: ${out}`)), 30000);
    child.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) {
        clearTimeout(timer);
        resolve(m[0]);
      }
    });
    child.on("exit", (code) => reject(new Error(`punos serve exited (${code}): ${out}`)));
  });
  return {
    url,
    dir,
    shader,
    /// Replaces the file the way editors do: a new file renamed over the old one.
    write(text) {
      const temp = join(dir, ".weave.wgsl.tmp");
      writeFileSync(temp, text);
      renameSync(temp, shader);
    },
    read: () => readFileSync(shader, "utf8"),
    /// A library file (`lib/NAME`): read it, or replace it as an editor does.
    readLibrary: (name) => readFileSync(join(dir, "lib", name), "utf8"),
    writeLibrary(name, text) {
      const temp = join(dir, "lib", `.${name}.tmp`);
      writeFileSync(temp, text);
      renameSync(temp, join(dir, "lib", name));
    },
    stop() {
      child.kill();
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

export async function browser() {
  const profile = mkdtempSync(join(tmpdir(), "punos-chromium-"));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM ?? "/usr/bin/chromium",
    headless: true,
    args: [...GPU_FLAGS, ...QUIET_FLAGS],
    viewport: { width: 1100, height: 720 },
  });
  return {
    context,
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/// The canvas as a decoded picture; `rect` is where the App's viewport shows the scene
/// (the page publishes it as `data-viewport` once the scene is first shown).
export async function shot(page, keep) {
  const canvas = page.locator("#punos");
  // A software adapter drawing the plain weave's check or compiling a weave pipeline holds the
  // page's frames for seconds (SwiftShader, WebGL2: 1.8 s and 8.5 s on an idle machine, tens
  // on a loaded one); the screenshot waits for a frame, so it is given as long as a step.
  const png = await canvas.screenshot({ timeout: 120000 });
  // PUNOS_SHOTS=DIR keeps the pictures the tests name, to look at.
  if (keep && process.env.PUNOS_SHOTS) writeFileSync(join(process.env.PUNOS_SHOTS, `${keep}.png`), png);
  const picture = decodePng(png);
  const at = await canvas.getAttribute("data-viewport");
  if (at) {
    // Physical pixels, as the screenshot's. Inset: the border and the mesh's edges are not
    // the weave.
    const [x, y, w, h] = at.split(",").map(Number);
    picture.rect = {
      x: x + Math.round(w * 0.3),
      y: y + Math.round(h * 0.35),
      w: Math.round(w * 0.4),
      h: Math.round(h * 0.3),
    };
  }
  return picture;
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/// Polls screenshots until `done(picture)` holds; returns the picture and the time it took.
export async function until(page, done, what, timeoutMs = 60000) {
  const started = Date.now();
  let last;
  while (Date.now() - started < timeoutMs) {
    last = await shot(page);
    if (done(last)) return { picture: last, ms: Date.now() - started };
    await sleep(100);
  }
  const detail = last ? JSON.stringify(measure(last, viewport(last))) : "no picture";
  throw new Error(`${what}: not within ${timeoutMs} ms (last: ${detail})`);
}

/// The part of the canvas where the scene is drawn (the App's controls sit beside it).
export function viewport(picture) {
  return picture.rect ?? { x: 0, y: 0, w: picture.width, h: picture.height };
}

/// The centre of the viewport shows the weave (before the viewport is known: no).
export const woven = (picture) => picture.rect !== undefined && looksWoven(measure(picture, viewport(picture)));

/// Opens the playground and waits for the first frame that shows the weave. Returns the
/// backend it reports and the time from navigation to that frame.
export async function open(context, url) {
  const page = await context.newPage();
  const messages = [];
  page.on("console", (m) => messages.push(`${m.type()}: ${m.text()}`));
  page.on("pageerror", (e) => messages.push(`pageerror: ${e.message}`));
  // The console names a failed load but not what it was: the response does.
  page.on("response", (r) => r.status() >= 400 && messages.push(`http ${r.status()}: ${r.url()}`));
  // What the wasm cost on the wire: its Content-Encoding and the bytes of its body as sent.
  const wasm = new Promise((resolve) => {
    page.on("response", async (r) => {
      if (!r.url().endsWith(".wasm")) return;
      const sizes = await r.request().sizes();
      resolve({ encoding: r.headers()["content-encoding"], bytes: sizes.responseBodySize });
    });
  });
  const started = Date.now();
  await page.goto(url);
  let backend;
  try {
    await page.waitForFunction(
      () => document.documentElement.dataset.backend,
      null,
      { timeout: 60000 },
    );
    backend = await page.evaluate(() => document.documentElement.dataset.backend);
    await until(page, woven, "the weave on screen");
  } catch (e) {
    throw new Error(`${e.message}\npage console:\n${messages.join("\n")}`);
  }
  return { page, backend, firstFrameMs: Date.now() - started, messages,
    wasm: await Promise.race([wasm, sleep(2000).then(() => null)]) };
}

/// The page's status line for the shader (the compile result, with line:column on error).
export const shaderStatus = (page) => page.locator("#shader-status").textContent();
