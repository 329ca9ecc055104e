-- End-to-end test of `:SrtrGenerate` (issue 28) on a copy of fig3 whose
-- srtr.toml names `attacker.hpp` in `[codegen]` and whose attacker.hpp is
-- stale (tests/neovim.rs writes both and runs it):
--
--   SRTR_BIN=target/debug/srtr SRTR_E2E_DIR=<the copy> \
--   SRTR_E2E_PLUGIN=editors/neovim SRTR_E2E_LOG=<log file> \
--   nvim --headless -u NONE -i NONE -n -c 'luafile tests/editors/neovim/generate.lua'
--
-- It `:edit`s attacker.rsm, waits for `codegen-stale` on srtr.toml, runs
-- `:SrtrGenerate`, waits for its message, and waits for the diagnostic to
-- go (the command writes the generated buffer; the server sees the file
-- change on disk). The Rust side then checks attacker.hpp on disk.

local bin = assert(os.getenv('SRTR_BIN'), 'SRTR_BIN: the srtr binary')
local dir = assert(os.getenv('SRTR_E2E_DIR'), 'SRTR_E2E_DIR: a copy of samples/fig3')
local plugin = assert(os.getenv('SRTR_E2E_PLUGIN'), 'SRTR_E2E_PLUGIN: editors/neovim')

local t = dofile(vim.fn.fnamemodify(debug.getinfo(1, 'S').source:sub(2), ':h') .. '/support.lua')
local log, check, wait_for, codes, published = t.log, t.check, t.wait_for, t.codes, t.published

local function main()
  vim.lsp.set_log_level('debug')
  log('nvim', { version = vim.version(), lsp_log = vim.lsp.get_log_path() })
  local project_uri = vim.uri_from_fname(dir .. '/srtr.toml')

  vim.opt.rtp:prepend(plugin)
  vim.cmd('filetype plugin on')
  local attached = {}
  require('srtr').setup({
    cmd = { bin, 'lsp' },
    on_attach = function(client, bufnr)
      attached[#attached + 1] = { client = client.id, buf = bufnr }
    end,
  })
  check(vim.fn.exists(':SrtrGenerate') == 2, 'setup defines :SrtrGenerate')

  vim.cmd('edit attacker.rsm')
  wait_for('the plugin to start and attach the server', function()
    return #attached > 0
  end)
  local client_id = attached[1].client
  wait_for('the server to initialize', function()
    local client = vim.lsp.get_client_by_id(client_id)
    return client ~= nil and client.initialized
  end)

  wait_for('codegen-stale on srtr.toml', function()
    return t.has(codes(published[project_uri]), 'codegen-stale')
  end)
  log('stale', published[project_uri])

  vim.cmd('SrtrGenerate')
  t.wait_for_message('srtr: generated `attacker.hpp`')
  local hpp = t.buffer_named(dir .. '/attacker.hpp')
  check(hpp ~= nil and not vim.bo[hpp].modified, 'attacker.hpp is loaded and written', hpp)

  wait_for('codegen-stale to go', function()
    return published[project_uri] ~= nil and not t.has(codes(published[project_uri]), 'codegen-stale')
  end, t.REPAIR_MS)
  log('current', published[project_uri])

  vim.cmd('SrtrGenerate')
  t.wait_for_message('srtr: every generated file is up to date')
  t.pass({ sample = 'fig3', generated = 'attacker.hpp' })
end

t.run(main)
