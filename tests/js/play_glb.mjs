// Open the GLB player page in headless Chromium, screenshot it at the given animation times.
// Usage: node tests/js/play_glb.mjs PAGE_URL OUT_PREFIX TIME...   -> OUT_PREFIX_0.png, ...; JSON info on stdout.
// CHROMIUM overrides the browser (default /usr/bin/chromium); software WebGL through SwiftShader.
import { chromium } from "playwright-core";

const [url, outPrefix, ...times] = process.argv.slice(2);
if (!url || !outPrefix || times.length === 0) {
  console.error("usage: node play_glb.mjs PAGE_URL OUT_PREFIX TIME...");
  process.exit(2);
}
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: [
    "--no-sandbox", "--disable-quic", "--no-first-run", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--use-gl=angle", "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
  ],
});
try {
  const page = await browser.newPage({ viewport: { width: 640, height: 480 } });
  const logs = [];
  page.on("console", (message) => logs.push(`${message.type()}: ${message.text()}`));
  page.on("pageerror", (error) => logs.push(`pageerror: ${error}`));
  await page.goto(url);
  await page.waitForFunction(() => window.playerReady || window.playerError, null, { timeout: 60000 });
  const error = await page.evaluate(() => window.playerError);
  if (error) throw new Error(`GLTFLoader failed: ${error}\n${logs.join("\n")}`);
  const shots = [];
  for (const [index, time] of times.entries()) {
    await page.evaluate((t) => window.showAt(t), Number(time));
    const path = `${outPrefix}_${index}.png`;
    await page.locator("canvas").screenshot({ path });
    shots.push(path);
  }
  const info = await page.evaluate(() => window.playerInfo);
  console.log(JSON.stringify({ ...info, shots, logs }));
} finally {
  await browser.close();
}
