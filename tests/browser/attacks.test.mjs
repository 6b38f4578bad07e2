// The running `punos serve` refuses what a hostile page or a rebound DNS name would send, over
// plain HTTP (raw request lines and headers, as no browser would send them).
import { test, before, after } from "node:test";
import assert from "node:assert/strict";
import { request } from "node:http";
import { readFileSync } from "node:fs";
import { serve } from "./harness.mjs";

let server, port;

before(async () => {
  server = await serve();
  port = Number(new URL(server.url).port);
});
after(() => server.stop());

function http(method, path, headers = {}, body = "") {
  return new Promise((resolve, reject) => {
    const req = request(
      {
        host: "127.0.0.1",
        port,
        method,
        path,
        headers: { Host: `127.0.0.1:${port}`, "Content-Length": Buffer.byteLength(body), ...headers },
      },
      (res) => {
        let data = "";
        res.on("data", (d) => (data += d));
        res.on("end", () => resolve({ status: res.statusCode, headers: res.headers, body: data }));
      },
    );
    req.on("error", reject);
    req.end(body);
  });
}

const etag = async () => (await http("GET", "/shader")).headers.etag;

test("path traversal is refused and nothing outside the bundle is served", async () => {
  for (const path of ["/../Cargo.toml", "/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2fetc%2fpasswd", "/a/../../x"]) {
    const r = await http("GET", path);
    assert.equal(r.status, 400, path);
    assert.match(r.body, /traversal/);
  }
  for (const path of ["/weave.wgsl", "/etc/passwd", "/.git"]) {
    assert.equal((await http("GET", path)).status, 404, path);
  }
});

test("writes to anything but the shader are refused", async () => {
  const tag = await etag();
  for (const [method, path] of [["PUT", "/index.html"], ["POST", "/punos.js"], ["DELETE", "/shader"], ["PUT", "/x"]]) {
    const r = await http(method, path, { "If-Match": tag }, "pwned");
    assert.equal(r.status, 405, `${method} ${path}`);
  }
  assert.doesNotMatch(readFileSync(`${process.env.PUNOS_BUNDLE}/index.html`, "utf8"), /pwned/);
});

test("a body over the limit is refused", async () => {
  const original = server.read();
  const r = await http("PUT", "/shader", { "If-Match": await etag() }, "/".repeat(1024 * 1024 + 1));
  assert.equal(r.status, 413);
  assert.equal(server.read(), original);
});

test("a save without If-Match or against an older version is refused", async () => {
  const original = server.read();
  assert.equal((await http("PUT", "/shader", {}, "// blind")).status, 428);
  const r = await http("PUT", "/shader", { "If-Match": '"0000"' }, "// stale");
  assert.equal(r.status, 412);
  assert.equal(server.read(), original);
});

test("a foreign Host (DNS rebinding) or Origin is refused", async () => {
  const original = server.read();
  const tag = await etag();
  const rebound = await http("GET", "/shader", { Host: `attacker.example:${port}` });
  assert.equal(rebound.status, 403);
  assert.doesNotMatch(rebound.body, /struct Params/);
  assert.equal((await http("PUT", "/shader", { Host: `attacker.example:${port}`, "If-Match": tag }, "//x")).status, 403);
  assert.equal((await http("PUT", "/shader", { Origin: "http://attacker.example", "If-Match": tag }, "//x")).status, 403);
  assert.equal((await http("GET", "/events", { Origin: "http://attacker.example" })).status, 403);
  assert.equal(server.read(), original);
});
