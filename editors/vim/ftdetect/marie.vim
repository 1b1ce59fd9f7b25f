" MARIE plan language: plans, macro libraries and scripted worlds.
autocmd BufNewFile,BufRead *.plan,*.macro,*.world setfiletype marie
