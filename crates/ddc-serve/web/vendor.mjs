// Copies the pinned three.js build files the viewer needs from node_modules into ../assets,
// where the server embeds them (include_bytes!), so that the binary works offline.
//
//   cd crates/ddc-serve/web && npm ci && npm run vendor
//
// The version is the one package-lock.json pins; rerun after changing it and commit
// ../assets with the result.
import { copyFileSync, mkdirSync, readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const three = join(here, "node_modules", "three");
const assets = join(here, "..", "assets");
const files = [
  ["build/three.module.min.js", "three.module.min.js"],
  ["build/three.core.min.js", "three.core.min.js"],
  ["examples/jsm/controls/OrbitControls.js", "OrbitControls.js"],
  ["LICENSE", "three-LICENSE"],
];
mkdirSync(assets, { recursive: true });
for (const [from, to] of files) {
  copyFileSync(join(three, from), join(assets, to));
}
const { version } = JSON.parse(readFileSync(join(three, "package.json"), "utf8"));
console.log(`vendored three ${version} into ${assets}: ${files.map((f) => f[1]).join(", ")}`);
