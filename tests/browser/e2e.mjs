// The end-to-end test of `illume serve` in Debian's Chromium, headless:
// load the page, move a slider and see the image change, click a pixel and
// see its explanation, switch to a term image.
//
//   node e2e.mjs http://127.0.0.1:PORT/ [SCREENSHOT_DIR]
//
// Exits 0 when every check passes, 1 with a message otherwise. With
// SCREENSHOT_DIR, it saves default.png, slider.png and explain.png there.

import { chromium } from "playwright-core";
import { createHash } from "node:crypto";
import { mkdtempSync, readFileSync, rmSync } from "node:fs";
import { tmpdir } from "node:os";
import { join } from "node:path";

const url = process.argv[2];
const shots = process.argv[3];
if (!url) {
  console.error("usage: node e2e.mjs URL [SCREENSHOT_DIR]");
  process.exit(2);
}

const profile = mkdtempSync(join(tmpdir(), "illume-e2e-"));
let failed = false;
const check = (ok, what) => {
  console.log(`${ok ? "ok" : "FAILED"}: ${what}`);
  if (!ok) failed = true;
};

// The bytes of the image on screen, hashed.
async function imageHash(page) {
  const bytes = await page.evaluate(async () => {
    const img = document.getElementById("image");
    const data = await (await fetch(img.src)).arrayBuffer();
    return Array.from(new Uint8Array(data));
  });
  return createHash("sha256").update(Buffer.from(bytes)).digest("hex");
}

// Waits until the full image of a generation newer than `after` is on screen.
async function fullImageAfter(page, after) {
  await page.waitForFunction(
    (g) => {
      const img = document.getElementById("image");
      return img.dataset.kind === "full" && Number(img.dataset.generation) > g && img.complete && img.naturalWidth > 0;
    },
    after,
    { timeout: 60000 },
  );
  return Number(await page.getAttribute("#image", "data-generation"));
}

// Whole-array context (`launchPersistentContext`) so that the profile folder is ours and fresh.
const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  viewport: { width: 1680, height: 980 },
  args: [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--disable-quic",
  ],
});
try {
  const page = context.pages()[0] || (await context.newPage());
  const errors = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("console", (m) => { if (m.type() === "error") errors.push(`${m.text()} (${m.location().url})`); });
  // Nothing but the servers (this one, and WARNED_URL's below): any other
  // request is a bug (no CDN, no network).
  const origins = [url, process.env.WARNED_URL].filter(Boolean).map((u) => new URL(u).origin);
  const foreign = [];
  await page.route("**/*", (route) => {
    const u = route.request().url();
    if (origins.some((o) => u.startsWith(o)) || u.startsWith("blob:") || u.startsWith("data:")) return route.continue();
    foreign.push(u);
    return route.abort();
  });

  await page.goto(url);
  let generation = await fullImageAfter(page, 0);
  const status = await page.textContent("#status");
  check(/full image \d+x\d+/.test(status), `the page shows the full image (${status})`);
  const sliders = await page.locator("#controls input[type=range]").count();
  check(sliders >= 10, `controls are generated from the scene (${sliders} sliders)`);
  await page.waitForSelector('img[data-plot="attenuation"][src^="blob:"]', { timeout: 30000 });
  check(true, "the f_att(d) plot is shown beside the light controls");
  if (shots) await page.screenshot({ path: join(shots, "default.png") });
  const before = await imageHash(page);

  // Move a slider: the first light's x position, by keyboard then mouse.
  const slider = page.locator('input[data-id="lights.0.position.x"]');
  check((await slider.count()) === 1, "the first light's x slider exists");
  await slider.scrollIntoViewIfNeeded();
  const box = await slider.boundingBox();
  await page.mouse.move(box.x + box.width * 0.5, box.y + box.height / 2);
  await page.mouse.down();
  for (let i = 1; i <= 8; i++) await page.mouse.move(box.x + box.width * (0.5 + i * 0.05), box.y + box.height / 2, { steps: 2 });
  const sawPreview = await page
    .waitForFunction(() => document.getElementById("image").dataset.kind === "preview", null, { timeout: 10000 })
    .then(() => true, () => false);
  check(sawPreview, "a reduced-size preview is shown while the slider moves");
  await page.mouse.up();
  generation = await fullImageAfter(page, generation);
  const after = await imageHash(page);
  check(after !== before, "the image changed after the slider moved");
  if (shots) await page.screenshot({ path: join(shots, "slider.png") });

  // Click a pixel near the red sphere's highlight: its explanation.
  await page.locator("#image").scrollIntoViewIfNeeded();
  const img = await page.locator("#image").boundingBox();
  await page.mouse.click(img.x + img.width * 0.295, img.y + img.height * 0.5);
  await page.waitForSelector("#explanation[data-pixel] table", { timeout: 30000 });
  const text = await page.textContent("#explanation");
  check(/N·L/.test(text) && /fatt|f att|att/.test(text.replace(/\s+/g, " ")), "the explanation names N·L and f_att");
  check(/Ia·ka|I a·k a|ambient/.test(text), "the explanation shows the ambient term");
  if (shots) await page.screenshot({ path: join(shots, "explain.png"), fullPage: true });

  // The explanation follows a parameter change.
  const explained = await page.textContent("#explanation");
  await page.selectOption('select[data-id="render.specular"]', "blinn");
  await fullImageAfter(page, generation);
  const followed = await page
    .waitForFunction((t) => document.getElementById("explanation").textContent !== t, explained, { timeout: 30000 })
    .then(() => true, () => false);
  check(followed, "the explanation is updated when a parameter changes");
  check(/N·H/.test(await page.textContent("#explanation")), "Blinn–Phong shows N·H");

  // A term image.
  generation = Number(await page.getAttribute("#image", "data-generation"));
  const full = await imageHash(page);
  await page.selectOption("#image-select", "diffuse");
  await fullImageAfter(page, generation);
  check((await imageHash(page)) !== full, "the diffuse term image differs from the image");

  // Save: the scene as TOML (with the edits) and the image as PNG.
  const [toml] = await Promise.all([page.waitForEvent("download"), page.click("#save-toml")]);
  const saved = readFileSync(await toml.path(), "utf8");
  check(toml.suggestedFilename().endsWith(".toml") && /\[\[lights\]\]/.test(saved) && /specular = "blinn"/.test(saved), `Save scene downloads the edited TOML (${toml.suggestedFilename()})`);
  const [png] = await Promise.all([page.waitForEvent("download"), page.click("#save-png")]);
  const bytes = readFileSync(await png.path());
  check(bytes.subarray(1, 4).toString() === "PNG" && png.suggestedFilename() === "illume.diffuse.png", `Save image downloads the PNG shown (${png.suggestedFilename()})`);

  // The default scene's files need no repair: no warnings shown.
  check(await page.locator("#warnings").isHidden(), "no warnings for the default scene");
  // A scene whose MTL file the loader repaired (WARNED_URL, a second server):
  // the page lists the warnings as `illume render` prints them.
  if (process.env.WARNED_URL) {
    await page.goto(process.env.WARNED_URL);
    await page.waitForSelector("#warnings:not([hidden])", { timeout: 30000 });
    const text = await page.textContent("#warnings");
    check(/warning: .*cornell-light\.mtl:7: Ka 20 20 20 is outside \[0, 1\]; clamped to 1 1 1/.test(text), `the page shows the file's warnings (${text})`);
    await fullImageAfter(page, 0);
    if (shots) await page.screenshot({ path: join(shots, "warnings.png") });
  }

  check(foreign.length === 0, `no request left the server (${foreign.join(", ") || "none"})`);
  check(errors.length === 0, `no script errors (${errors.join("; ") || "none"})`);
} catch (error) {
  check(false, String(error && error.stack ? error.stack : error));
} finally {
  await context.close();
  rmSync(profile, { recursive: true, force: true });
}
process.exit(failed ? 1 : 0);
