// Validate a .glb/.gltf with the Khronos glTF validator; print its JSON report on stdout.
// Usage: node tests/js/validate_gltf.mjs FILE   (exit 0 with a report, 2 when the file cannot be read)
import { readFile } from "node:fs/promises";
import { basename } from "node:path";
import { validateBytes, version } from "gltf-validator";

const file = process.argv[2];
if (!file) {
  console.error("usage: node validate_gltf.mjs FILE");
  process.exit(2);
}
try {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validateBytes(bytes, { uri: basename(file), maxIssues: 100 });
  report.validatorVersion = version();
  console.log(JSON.stringify(report));
} catch (error) {
  console.error(`cannot validate ${file}: ${error}`);
  process.exit(2);
}
