// Validates a .glb with Khronos' glTF-Validator (npm `gltf-validator`, installed by
// scripts/browser-test.sh into VALIDATOR_DIR): prints the counts and every error or warning,
// exits 1 on an error. Usage: VALIDATOR_DIR=DIR/node_modules node scripts/validate_glb.mjs FILE.glb
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
const require = createRequire(process.env.VALIDATOR_DIR + "/");
const validator = require("gltf-validator");
const path = process.argv[2];
const report = await validator.validateBytes(new Uint8Array(readFileSync(path)));
const i = report.issues;
console.log(`${path}: ${i.numErrors} errors, ${i.numWarnings} warnings (glTF-Validator ${report.validatorVersion})`);
for (const m of i.messages.filter((m) => m.severity <= 1)) console.log(`  ${m.code}: ${m.message} ${m.pointer ?? ""}`);
process.exit(i.numErrors === 0 ? 0 : 1);
