#!/usr/bin/env node
// Runs the Khronos glTF-Validator (npm `gltf-validator`, pinned in tools/package.json) on each
// FILE (.glb or .gltf, external buffers resolved beside it) and prints every issue it reports.
//
// Usage: node tools/validate-gltf.mjs FILE...
// Exit status: 0 when every file has 0 errors and 0 warnings, 1 otherwise, 2 on bad usage.
// One summary line per file: `FILE: N errors, N warnings, N infos, N hints`.

import { readFile } from "node:fs/promises";
import path from "node:path";
import { createRequire } from "node:module";

const require = createRequire(import.meta.url);
let validator;
try {
  validator = require("gltf-validator");
} catch {
  console.error("validate-gltf: gltf-validator is not installed; run `npm ci` in tools/ (scripts/setup.sh does)");
  process.exit(2);
}

const files = process.argv.slice(2);
if (files.length === 0) {
  console.error("usage: node tools/validate-gltf.mjs FILE...");
  process.exit(2);
}

const severities = ["error", "warning", "info", "hint"];
let failed = false;
for (const file of files) {
  let bytes;
  try {
    bytes = new Uint8Array(await readFile(file));
  } catch (err) {
    console.error(`${file}: cannot read: ${err.message}`);
    failed = true;
    continue;
  }
  let report;
  try {
    report = await validator.validateBytes(bytes, {
      uri: path.basename(file),
      maxIssues: 0,
      writeTimestamp: false,
      externalResourceFunction: (uri) =>
        readFile(path.resolve(path.dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
    });
  } catch (err) {
    console.error(`${file}: the validator could not read it: ${err}`);
    failed = true;
    continue;
  }
  const issues = report.issues;
  for (const m of issues.messages) {
    console.log(`${file}: ${severities[m.severity] ?? m.severity} ${m.code} at ${m.pointer ?? "-"}: ${m.message}`);
  }
  console.log(
    `${file}: ${issues.numErrors} errors, ${issues.numWarnings} warnings, ${issues.numInfos} infos, ${issues.numHints} hints`,
  );
  if (issues.numErrors > 0 || issues.numWarnings > 0) failed = true;
}
process.exit(failed ? 1 : 0);
