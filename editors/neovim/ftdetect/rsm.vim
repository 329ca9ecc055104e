" RSM machines (srtr's robot state machine language) are `*.rsm` files.
" Vim script, not Lua, so that Neovim 0.7 picks it up as well as 0.8+.
autocmd BufNewFile,BufRead *.rsm setfiletype rsm
