// Parses each Mermaid file named on the command line with Mermaid's own parser; prints
// "FAIL <file> <error>" for each one it rejects and exits 1 if any. Run from a folder
// whose node_modules holds `mermaid` and `jsdom` (tests/test_diagram_compose.py does).
import { readFileSync } from "node:fs";
import { JSDOM } from "jsdom";

const dom = new JSDOM("<!doctype html><html><body></body></html>");
globalThis.window = dom.window;
globalThis.document = dom.window.document;
const mermaid = (await import("mermaid")).default;
let failed = 0;
for (const file of process.argv.slice(2)) {
  try {
    await mermaid.parse(readFileSync(file, "utf8"));
  } catch (error) {
    failed += 1;
    console.log("FAIL", file, String(error.message || error));
  }
}
process.exit(failed ? 1 : 0);
