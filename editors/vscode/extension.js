// Starts `smdl lsp` (the command in the setting `smdl.command`) for TOML and YAML files.
// The server stays silent on files that are not specs, so it can attach to every one of them.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const [command, ...args] = vscode.workspace.getConfiguration("smdl").get("command", ["smdl", "lsp"]);
  client = new LanguageClient(
    "smdl",
    "smdl",
    { command, args },
    {
      documentSelector: [
        { scheme: "file", language: "toml" },
        { scheme: "file", language: "yaml" },
      ],
      synchronize: { fileEvents: vscode.workspace.createFileSystemWatcher("**/*.{toml,yaml,yml}") },
    },
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
