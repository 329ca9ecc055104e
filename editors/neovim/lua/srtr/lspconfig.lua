--- Registers `srtr` as a server of nvim-lspconfig, for configs that start
--- every server through it:
---
---   require("srtr.lspconfig")
---   require("lspconfig").srtr.setup({ on_attach = …, capabilities = … })
---   require("srtr").setup({ autostart = false }) -- commands and highlights
---
--- It only registers the configuration; lspconfig starts the server. It
--- attaches to RSM buffers only (srtr.toml is filetype `toml`, shared with
--- every other TOML file); the server reads srtr.toml from disk all the same.

local ok, configs = pcall(require, 'lspconfig.configs')
if not ok then
  error('srtr.lspconfig: nvim-lspconfig is not installed '
    .. '(https://github.com/neovim/nvim-lspconfig); without it, use require("srtr").setup()', 0)
end
local util = require('lspconfig.util')

if configs.srtr == nil then
  configs.srtr = {
    default_config = {
      cmd = { 'srtr', 'lsp' },
      filetypes = { 'rsm' },
      root_dir = util.root_pattern('srtr.toml', '.git'),
      single_file_support = true,
    },
    docs = {
      description = [[
srtr lsp, the language server of RSM (robot state machines): diagnostics,
repairability of parameters in semantic tokens, residual hovers at a trace
timestep, and parameter repair from corrections. The binary comes from the
srtr repository (`cargo install --path .`).
]],
    },
  }
end

return configs.srtr
