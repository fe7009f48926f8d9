// Starts `cellc lsp` for .cell files. Everything else (diagnostics, hover,
// definition, outline, completion, formatting) comes from the server.
const vscode = require("vscode");
const { LanguageClient } = require("vscode-languageclient/node");

let client;

function activate(context) {
  const command = vscode.workspace.getConfiguration("cellc").get("path") || "cellc";
  const server = { command, args: ["lsp"] };
  client = new LanguageClient(
    "cellc",
    "cellc language server",
    { run: server, debug: server },
    { documentSelector: [{ scheme: "file", language: "cell" }, { scheme: "untitled", language: "cell" }] }
  );
  context.subscriptions.push(client);
  return client.start();
}

function deactivate() {
  return client ? client.stop() : undefined;
}

module.exports = { activate, deactivate };
