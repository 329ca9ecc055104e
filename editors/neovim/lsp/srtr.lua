-- srtr lsp for Neovim 0.11's `vim.lsp.config` / `vim.lsp.enable("srtr")`,
-- an alternative to require("srtr").setup() starting the client (call
-- setup({ autostart = false }) then, for the commands and highlights).
return {
  cmd = { 'srtr', 'lsp' },
  filetypes = { 'rsm' },
  root_markers = { 'srtr.toml', '.git' },
}
