import { browser, open, serve, shot, sleep } from "./harness.mjs";
import { writeFileSync } from "node:fs";
const server = await serve();
const chrome = await browser();
for (const [name, q] of [["webgpu", ""], ["webgl", "?backend=webgl"]]) {
  const { page, backend, firstFrameMs } = await open(chrome.context, server.url + q);
  console.log(name, backend, firstFrameMs);
  await sleep(1500);
  await page.screenshot({ path: `/tmp/walk/${name}-first.png`, timeout: 120000 });
  await page.close();
}
// A twill from the shipped patterns, band-limiting asked.
const { page } = await open(chrome.context, server.url + "?effect=aa_mode=bandlimit");
const twill = (await import("node:fs")).readFileSync(process.env.PUNOS_SHADER.replace("weave.wgsl", "patterns/twill_2_2.wgsl"), "utf8");
server.write(twill);
await page.waitForFunction(() => /drawn prefilter/.test(document.querySelector("#drawn-status")?.textContent ?? ""), null, { timeout: 90000 });
await sleep(3000);
console.log(await page.evaluate(() => document.querySelector("#drawn-status")?.textContent));
console.log(await page.evaluate(() => document.querySelector("#shader-status")?.textContent));
await page.screenshot({ path: `/tmp/walk/twill-bandlimit.png`, timeout: 120000 });
await page.close();
await chrome.close();
server.stop();
