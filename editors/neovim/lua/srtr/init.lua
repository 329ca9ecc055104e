--- srtr for Neovim: starts `srtr lsp`, the language server of RSM, for
--- machines (`*.rsm`) and their project files (`srtr.toml`), and defines the
--- commands and highlight groups of lua/srtr/commands.lua and
--- lua/srtr/highlight.lua.
---
--- Neovim 0.8 and later start the client with `vim.lsp.start`, which keeps
--- one client per root itself; Neovim 0.7 has only `vim.lsp.start_client`
--- and `vim.lsp.buf_attach_client`, so this module keeps that table there.
--- It sets no keymaps, installs nothing (the `srtr` binary comes from
--- `cargo install`, the tree-sitter parser from nvim-treesitter) and does not
--- need nvim-lspconfig (lua/srtr/lspconfig.lua is the way to use that).

local M = {}

local uv = vim.uv or vim.loop

--- The client's name; the commands look for a client of this name, so they
--- work with a client started by nvim-lspconfig too.
M.name = 'srtr'

--- The options this module reads. Every other key of `setup`'s options goes
--- to the client's configuration as it is (`on_attach`, `capabilities`,
--- `on_exit`, `handlers`, `flags`, …).
local own_options = {
  -- The server's command line.
  cmd = { 'srtr', 'lsp' },
  -- Start the server for RSM buffers and srtr.toml as they are opened.
  autostart = true,
  -- Files whose nearest folder is the root; without one, the file's folder.
  root_markers = { 'srtr.toml', '.git' },
}

--- What `setup` was given: this module's options, and the client's.
local config = nil

--- Roots and their client ids, on Neovim 0.7 only.
local clients_by_root = {}

local function has(version)
  return vim.fn.has('nvim-' .. version) == 1
end

local function options()
  if config == nil then
    M.setup({ autostart = false })
  end
  return config
end

--- The options in effect: this module's (`cmd`, `autostart`,
--- `root_markers`) and, under `client`, those passed to the client; the
--- defaults before `setup`.
function M.config()
  return config or vim.tbl_extend('force', own_options, { client = {} })
end

--- The buffer is a file on disk, not a scratch buffer such as
--- `:SrtrShowResidual`'s; its name, or nil.
local function file_name(buf)
  if not vim.api.nvim_buf_is_valid(buf) or vim.bo[buf].buftype ~= '' then
    return nil
  end
  local name = vim.api.nvim_buf_get_name(buf)
  if name == '' or name:match('^%a[%w+.-]*://') then
    return nil
  end
  return name
end

--- The buffer is one the server reads and starts for: an RSM machine or a
--- `srtr.toml` on disk.
function M.is_srtr_buffer(buf)
  local name = file_name(buf)
  if name == nil then
    return false
  end
  local filetype = vim.bo[buf].filetype
  return filetype == 'rsm'
    or (filetype == 'toml' and vim.fn.fnamemodify(name, ':t') == 'srtr.toml')
end

--- The buffer may be a project's deployed ROS 2 parameters file (SPEC
--- 6.1): a YAML file on disk. The server is given it only when it already
--- runs for the buffer's root, so that its diagnostics and edits see the
--- buffer and its writes; a YAML file never starts a server.
local function is_params_buffer(buf)
  return file_name(buf) ~= nil and vim.bo[buf].filetype == 'yaml'
end

--- The running srtr client whose root is `root`, if any.
local function client_of_root(root)
  for _, client in ipairs(M.clients()) do
    if client.config.root_dir == root then
      return client
    end
  end
  return nil
end

--- Gives the client of `root` every loaded YAML buffer below it.
local function attach_params_buffers(root, id)
  for _, buf in ipairs(vim.api.nvim_list_bufs()) do
    if vim.api.nvim_buf_is_loaded(buf) and is_params_buffer(buf)
        and M.root_dir(vim.api.nvim_buf_get_name(buf)) == root
        and not vim.lsp.buf_is_attached(buf, id) then
      vim.lsp.buf_attach_client(buf, id)
    end
  end
end

--- The root of `path`: the nearest folder above it holding one of
--- `markers` (by default `srtr.toml` or `.git`), else the file's folder.
function M.root_dir(path, markers)
  markers = markers or options().root_markers
  local dir = vim.fn.fnamemodify(path, ':p:h')
  local current = dir
  while true do
    for _, marker in ipairs(markers) do
      if uv.fs_stat(current .. '/' .. marker) then
        return current
      end
    end
    local parent = vim.fn.fnamemodify(current, ':h')
    if parent == current then
      return dir
    end
    current = parent
  end
end

--- Every client named `srtr`, or the one attached to `buf`.
function M.clients(buf)
  local all = vim.lsp.get_clients and vim.lsp.get_clients() or vim.lsp.get_active_clients()
  local found = {}
  for _, client in ipairs(all) do
    if client.name == M.name and (buf == nil or vim.lsp.buf_is_attached(buf, client.id)) then
      found[#found + 1] = client
    end
  end
  return found
end

local warned_missing = false

--- The server's program runs, or the user was told once how to fix it.
local function server_found(cmd)
  if type(cmd) ~= 'table' or vim.fn.executable(cmd[1]) == 1 then
    return true
  end
  if not warned_missing then
    warned_missing = true
    -- Scheduled: an error message raised inside the FileType autocommand
    -- would abort whatever loaded the buffer (on 0.7, even a Lua caller).
    vim.schedule_wrap(vim.notify)(
      string.format(
        'srtr: `%s` is not an executable program, so the RSM language server does not start. '
          .. 'Install srtr (`cargo install --path .` in its repository) or pass its path: '
          .. 'require("srtr").setup({ cmd = { "/path/to/srtr", "lsp" } })',
        cmd[1]
      ),
      vim.log.levels.ERROR
    )
  end
  return false
end

--- The length of `line` in the client's position encoding.
local function encoded_length(line, encoding)
  if encoding == 'utf-8' then
    return #line
  end
  local units = 0
  for i = 1, #line do
    local byte = line:byte(i)
    if byte < 0x80 or byte >= 0xC0 then
      -- A character starts here; one beyond the BMP is two UTF-16 units.
      units = units + ((encoding ~= 'utf-32' and byte >= 0xF0) and 2 or 1)
    end
  end
  return units
end

--- Rewrites, in place, each insertion at the very end of a document
--- (after its last newline, at line = the buffer's line count) that ends
--- in a newline into the same text inserted at the end of the last line,
--- newline first. The text is the same; Neovim 0.8 to 0.11 apply the first
--- form with a stray blank line at the end (neovim/neovim#40133), and the
--- server appends corrections to srtr.toml that way.
function M.anchor_end_of_buffer_insertions(edit, encoding)
  local function fix(uri, edits)
    local buf = vim.uri_to_bufnr(uri)
    if not vim.api.nvim_buf_is_loaded(buf) then
      vim.fn.bufload(buf)
    end
    local count = vim.api.nvim_buf_line_count(buf)
    for _, text_edit in ipairs(edits) do
      local range = text_edit.range
      if range.start.line >= count and range['end'].line >= count and range.start.character == 0
        and range['end'].character == 0 and vim.endswith(text_edit.newText or '', '\n')
      then
        local last = vim.api.nvim_buf_get_lines(buf, count - 1, count, true)[1]
        local at = { line = count - 1, character = encoded_length(last, encoding) }
        text_edit.range = { start = at, ['end'] = vim.deepcopy(at) }
        text_edit.newText = '\n' .. text_edit.newText:sub(1, -2)
      end
    end
  end
  for uri, edits in pairs(edit.changes or {}) do
    fix(uri, edits)
  end
  for _, change in ipairs(edit.documentChanges or {}) do
    if change.textDocument ~= nil and change.edits ~= nil then
      fix(change.textDocument.uri, change.edits)
    end
  end
  return edit
end

local function apply_edit(err, result, ctx, handler_config)
  if result ~= nil and result.edit ~= nil then
    local client = vim.lsp.get_client_by_id(ctx.client_id)
    M.anchor_end_of_buffer_insertions(result.edit, client and client.offset_encoding or 'utf-16')
  end
  return vim.lsp.handlers['workspace/applyEdit'](err, result, ctx, handler_config)
end

local function client_config(root)
  local opts = options()
  local handlers = vim.tbl_extend('keep', opts.client.handlers or {}, {
    ['workspace/applyEdit'] = apply_edit,
  })
  return vim.tbl_extend('force', opts.client, {
    name = M.name,
    cmd = opts.cmd,
    root_dir = root,
    handlers = handlers,
  })
end

--- Starts the server for `buf`'s root, or reuses the running one, and
--- attaches it to `buf`. Returns the client id, or nil when `buf` is not an
--- RSM machine or srtr.toml, or the server cannot start.
function M.attach(buf)
  if buf == nil or buf == 0 then
    buf = vim.api.nvim_get_current_buf()
  end
  if is_params_buffer(buf) then
    local client = client_of_root(M.root_dir(vim.api.nvim_buf_get_name(buf)))
    if client == nil then
      return nil
    end
    vim.lsp.buf_attach_client(buf, client.id)
    return client.id
  end
  if not M.is_srtr_buffer(buf) or not server_found(options().cmd) then
    return nil
  end
  local root = M.root_dir(vim.api.nvim_buf_get_name(buf))
  local client_config_of_root = client_config(root)
  local id
  if has('0.8') then
    -- vim.lsp.start reuses a client of the same name and root. Neovim 0.8
    -- attaches it to the current buffer, hence the nvim_buf_call.
    vim.api.nvim_buf_call(buf, function()
      id = vim.lsp.start(client_config_of_root, { bufnr = buf })
    end)
  else
    id = clients_by_root[root]
    local client = id and vim.lsp.get_client_by_id(id)
    if client == nil or client.is_stopped() then
      id = vim.lsp.start_client(client_config_of_root)
      if id == nil then
        return nil
      end
      clients_by_root[root] = id
    end
    vim.lsp.buf_attach_client(buf, id)
  end
  if id ~= nil then
    attach_params_buffers(root, id)
  end
  return id
end

--- Stops every srtr client, waits for the servers to exit, and starts them
--- again for every RSM buffer and srtr.toml that is loaded.
function M.restart(on_done)
  local ids = {}
  for _, client in ipairs(M.clients()) do
    ids[#ids + 1] = client.id
  end
  vim.lsp.stop_client(ids)
  local waited, timer = 0, uv.new_timer()
  timer:start(20, 20, vim.schedule_wrap(function()
    waited = waited + 20
    local running = vim.tbl_filter(function(id)
      return vim.lsp.get_client_by_id(id) ~= nil
    end, ids)
    if #running > 0 and waited < 5000 then
      return
    end
    timer:stop()
    timer:close()
    if #running > 0 then
      -- The server did not answer `shutdown`; kill it.
      vim.lsp.stop_client(running, true)
    end
    clients_by_root = {}
    local started = {}
    for _, buf in ipairs(vim.api.nvim_list_bufs()) do
      if vim.api.nvim_buf_is_loaded(buf) then
        local id = M.attach(buf)
        if id ~= nil and not vim.tbl_contains(started, id) then
          started[#started + 1] = id
        end
      end
    end
    if on_done then
      on_done(started)
    end
  end))
end

--- Sets srtr up; `opts` may be empty. See `:help srtr-setup`.
function M.setup(opts)
  opts = opts or {}
  config = { client = {} }
  for key, value in pairs(opts) do
    if own_options[key] ~= nil then
      config[key] = value
    else
      config.client[key] = value
    end
  end
  for key, value in pairs(own_options) do
    if config[key] == nil then
      config[key] = value
    end
  end
  warned_missing = false

  require('srtr.highlight').setup()
  require('srtr.commands').setup()

  local group = vim.api.nvim_create_augroup('srtr', { clear = true })
  if config.autostart then
    vim.api.nvim_create_autocmd('FileType', {
      group = group,
      pattern = { 'rsm', 'toml', 'yaml' },
      desc = 'Start srtr lsp for RSM machines and srtr.toml; give it YAML files of its root',
      callback = function(args)
        M.attach(args.buf)
      end,
    })
    -- Buffers opened before setup (a plugin manager loading srtr on the
    -- `rsm` filetype) are attached now.
    for _, buf in ipairs(vim.api.nvim_list_bufs()) do
      if vim.api.nvim_buf_is_loaded(buf) and M.is_srtr_buffer(buf) then
        M.attach(buf)
      end
    end
  end
end

return M
