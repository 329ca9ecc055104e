--- `:checkhealth srtr`: the server runs, this Neovim can show what it
--- sends, and the tree-sitter parser and queries are found.

local M = {}

local health = vim.health or require('health')
local start = health.start or health.report_start
local ok = health.ok or health.report_ok
local warn = health.warn or health.report_warn
local error = health.error or health.report_error
local info = health.info or health.report_info

function M.check()
  start('srtr language server')
  local srtr = require('srtr')
  local cmd = srtr.config().cmd
  if type(cmd) ~= 'table' then
    info('cmd is a function; not checked')
  elseif vim.fn.executable(cmd[1]) ~= 1 then
    error(string.format('`%s` is not executable', cmd[1]), {
      'Install srtr: `cargo install --path .` in its repository',
      'or pass its path: require("srtr").setup({ cmd = { "/path/to/srtr", "lsp" } })',
    })
  else
    local version = vim.fn.system({ cmd[1], '--version' })
    if vim.v.shell_error == 0 then
      ok(string.format('%s: %s', vim.fn.exepath(cmd[1]), vim.trim(version)))
    else
      error(string.format('`%s --version` failed: %s', cmd[1], vim.trim(version)))
    end
  end
  local clients = srtr.clients()
  info(string.format('%d srtr client%s running', #clients, #clients == 1 and '' or 's'))

  start('srtr in this Neovim')
  if vim.fn.has('nvim-0.9') == 1 then
    ok('semantic tokens: repairable and unrepairable parameters are highlighted')
  else
    warn('Neovim ' .. tostring(vim.version().major) .. '.' .. tostring(vim.version().minor)
      .. ' has no semantic tokens: repairability shows in hovers only (0.9 or newer shows it)')
  end
  local parser = vim.api.nvim_get_runtime_file('parser/rsm.*', false)[1]
  if parser ~= nil then
    ok('tree-sitter parser: ' .. parser)
  else
    info('no tree-sitter parser for rsm (optional; see :help srtr-treesitter)')
  end
  local queries = vim.api.nvim_get_runtime_file('queries/rsm/highlights.scm', true)
  if #queries > 0 then
    ok('tree-sitter queries: ' .. table.concat(queries, ', '))
  else
    warn('queries/rsm/highlights.scm is not on the runtimepath')
  end
end

return M
