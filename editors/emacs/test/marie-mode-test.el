;;; marie-mode-test.el --- ERT tests of marie-mode -*- lexical-binding: t -*-

;;; Commentary:

;; Faces at chosen places of the samples in editors/samples, the indentation
;; of indent.plan, imenu entries, comments and the `marie check' error regexp.
;; Run: emacs --batch -Q -L editors/emacs -l editors/emacs/test/marie-mode-test.el
;;        -f ert-run-tests-batch-and-exit

;;; Code:

(require 'cl-lib)
(require 'ert)
(require 'marie-mode)

(defconst marie-test--samples
  (expand-file-name "../../samples"
                    (file-name-directory (or load-file-name buffer-file-name))))

(defmacro marie-test--with-sample (name &rest body)
  "Run BODY in a fontified `marie-mode' buffer visiting sample NAME."
  (declare (indent 1))
  `(let ((buffer (find-file-noselect (expand-file-name ,name marie-test--samples))))
     (unwind-protect
         (with-current-buffer buffer
           (font-lock-ensure)
           ,@body)
       (kill-buffer buffer))))

(defmacro marie-test--with-text (text &rest body)
  "Run BODY in a fontified `marie-mode' buffer holding TEXT."
  (declare (indent 1))
  `(with-temp-buffer
     (insert ,text)
     (marie-mode)
     (font-lock-ensure)
     ,@body))

(defun marie-test--faces (context word)
  "The faces of the characters of WORD in the first line holding CONTEXT."
  (save-excursion
    (goto-char (point-min))
    (unless (search-forward context nil t)
      (error "Context %S not found" context))
    (let ((start (+ (match-beginning 0) (string-match-p (regexp-quote word) context))))
      (delete-dups
       (mapcar (lambda (pos)
                 (let ((face (get-text-property pos 'face)))
                   (if (listp face) (car face) face)))
               (number-sequence start (+ start (length word) -1)))))))

(defun marie-test--check-faces (expectations)
  "Check each (CONTEXT WORD FACE) of EXPECTATIONS in the current buffer."
  (dolist (expectation expectations)
    (pcase-let ((`(,context ,word ,face) expectation))
      (should (equal (list context word (marie-test--faces context word))
                     (list context word (list face)))))))

(ert-deftest marie-mode-test-auto-mode ()
  (dolist (name '("hallway.plan" "bumpy.world" "library.macro"))
    (with-temp-buffer
      (setq buffer-file-name (expand-file-name name temporary-file-directory))
      (set-auto-mode)
      (should (eq major-mode 'marie-mode))
      (should (derived-mode-p 'prog-mode)))))

(ert-deftest marie-mode-test-plan-faces ()
  (marie-test--with-sample "hallway.plan"
    (marie-test--check-faces
     '(("// The hallway mission" "The hallway" font-lock-comment-face)
       ("import \"navigation.macro\"" "import" font-lock-keyword-face)
       ("import \"navigation.macro\"" "navigation.macro" font-lock-string-face)
       ("flags   { localized" "flags" font-lock-keyword-face)
       ("{ localized = true" "localized" font-lock-variable-name-face)
       ("localized = true" "true" font-lock-constant-face)
       ("sensors { obstacle" "obstacle" font-lock-variable-name-face)
       ("enum place {" "enum" font-lock-keyword-face)
       ("enum place {" "place" font-lock-type-face)
       ("{ hall, p2b" "p2b" font-lock-constant-face)
       ("operation plan_path(" "operation" font-lock-keyword-face)
       ("operation plan_path(" "plan_path" font-lock-function-name-face)
       ("(target: place)" "target" font-lock-variable-name-face)
       ("(target: place)" "place" font-lock-type-face)
       (": speed = 0.4" "speed" font-lock-type-face)
       ("= 0.4 m/s" "0.4" marie-number-face)
       ("= 0.4 m/s" "m/s" marie-unit-face)
       ("= 500 ms" "ms" marie-unit-face)
       ("/* The skeleton plan" "The skeleton" font-lock-comment-face)
       ("what the world takes away" "world" font-lock-comment-face)
       ("mission hallway {" "mission" font-lock-keyword-face)
       ("mission hallway {" "hallway" font-lock-type-face)
       ("final: at_end" "final" font-lock-builtin-face)
       ("final: at_end" "at_end" font-lock-variable-name-face)
       ("max_replans: 3" "3" marie-number-face)
       ("macros: replan;" "macros" font-lock-builtin-face)
       ("macros: replan;" "replan" font-lock-type-face)
       ("replan: off" "replan" font-lock-builtin-face)
       ("replan: off" "off" font-lock-constant-face)
       ("and go {" "and" font-lock-keyword-face)
       ("and go {" "go" marie-label-face)
       ("initial: localized, !obstacle" "!" font-lock-negation-char-face)
       ("initial: localized, !obstacle" "obstacle" font-lock-variable-name-face)
       ("simple plan: plan_path" "simple" font-lock-keyword-face)
       ("simple plan: plan_path" "plan" marie-label-face)
       ("simple plan: plan_path" "plan_path" font-lock-function-name-face)
       ("plan_path(target: p2)" "target" font-lock-variable-name-face)
       ("plan_path(target: p2)" "p2" font-lock-constant-face)
       ("timeout: 5 s" "timeout" font-lock-builtin-face)
       ("timeout: 5 s" "s" marie-unit-face)
       ("turn_on: path_found; }" "path_found" font-lock-variable-name-face)
       ("or retry {" "retry" marie-label-face)
       ("concurrency: any" "any" font-lock-constant-face)
       ("elementary follow_wall" "follow_wall" font-lock-function-name-face)
       ("(side: left, distance: 3 m)" "left" font-lock-constant-face)
       ("(side: left, distance: 3 m)" "m" marie-unit-face)
       ("macro replan {" "replan" font-lock-type-face)))))

(ert-deftest marie-mode-test-world-faces ()
  (marie-test--with-sample "bumpy.world"
    (marie-test--check-faces
     '(("world bumpy {" "world" font-lock-keyword-face)
       ("world bumpy {" "bumpy" font-lock-type-face)
       ("init: obstacle = false" "init" font-lock-builtin-face)
       ("init: obstacle = false" "obstacle" font-lock-variable-name-face)
       ("init: obstacle = false" "false" font-lock-constant-face)
       ("plan_path -> fail, ok" "plan_path" font-lock-function-name-face)
       ("plan_path -> fail, ok" "->" marie-operator-face)
       ("plan_path -> fail, ok" "fail" font-lock-constant-face)
       ("plan_path -> fail, ok" "ok" font-lock-constant-face)
       ("ok after 5 s @ 0.7 | fail" "after" font-lock-builtin-face)
       ("ok after 5 s @ 0.7 | fail" "@" marie-operator-face)
       ("ok after 5 s @ 0.7 | fail" "0.7" marie-number-face)
       ("plan_path(target: p2) -> fail" "p2" font-lock-constant-face)
       ("at 2 s: obstacle = true" "at" font-lock-builtin-face)
       ("at 2 s: obstacle = true" "obstacle" font-lock-variable-name-face)
       ("on drive_path + 1.5 s" "drive_path" font-lock-function-name-face)
       ("on drive_path + 1.5 s" "+" marie-operator-face)))))

(ert-deftest marie-mode-test-names-keep-their-role ()
  "Flags called like constants or units are flags; digits in names are no numbers."
  (marie-test--with-text "flags { all, ok, m, p2 }\nmission m {\n  final: all, !ok, m, p2;\n}\n"
    (marie-test--check-faces
     '(("{ all, ok, m, p2 }" "all" font-lock-variable-name-face)
       ("{ all, ok, m, p2 }" "p2" font-lock-variable-name-face)
       ("final: all, !ok, m, p2;" "all" font-lock-variable-name-face)
       ("final: all, !ok, m, p2;" "ok" font-lock-variable-name-face)
       ("final: all, !ok, m, p2;" "m" font-lock-variable-name-face)
       ("final: all, !ok, m, p2;" "p2" font-lock-variable-name-face)))))

(ert-deftest marie-mode-test-indentation ()
  (let ((expected (with-temp-buffer
                    (insert-file-contents (expand-file-name "indent.plan" marie-test--samples))
                    (buffer-string))))
    (marie-test--with-text (replace-regexp-in-string "^[ \t]+" "" expected)
      (indent-region (point-min) (point-max))
      (let ((actual (split-string (buffer-string) "\n"))
            (wanted (split-string expected "\n")))
        (should (equal (length actual) (length wanted)))
        (cl-loop for want in wanted for got in actual for line from 1
                 do (should (equal (list line got) (list line want))))))))

(ert-deftest marie-mode-test-imenu ()
  (marie-test--with-sample "hallway.plan"
    (let* ((index (funcall imenu-create-index-function))
           (names (lambda (menu) (mapcar #'car (cdr (assoc menu index))))))
      (should (equal (funcall names "Missions") '("hallway")))
      (should (equal (funcall names "Macros") '("replan")))
      (should (equal (funcall names "Nodes")
                     '("hallway/go" "hallway/go/plan" "hallway/go/retry" "hallway/go/move")))
      (should (equal (funcall names "Operations")
                     '("plan_path" "drive_path" "follow_wall" "watch")))))
  (marie-test--with-sample "bumpy.world"
    (should (equal (mapcar #'car (cdr (assoc "Worlds" (funcall imenu-create-index-function))))
                   '("bumpy")))))

(ert-deftest marie-mode-test-imenu-node-paths ()
  "Nodes are listed by path: unnamed composites by kind, repeated names numbered."
  (marie-test--with-text
      (concat "mission m {\n"
              "  and { simple a: go(); simple go(); simple go(); }\n"
              "  and { simple a: go(); /* or skipped { */ }\n"
              "  or pick { action both { elementary w: wait(); elementary w: wait(); } }\n"
              "}\n"
              "// and commented { }\n"
              "macro again { simple b: go(); }\n")
    (should (equal (mapcar #'car (cdr (assoc "Nodes" (funcall imenu-create-index-function))))
                   '("m/and/a" "m/and#2/a" "m/pick" "m/pick/both" "m/pick/both/w"
                     "m/pick/both/w#2" "again/b")))))

(ert-deftest marie-mode-test-comments ()
  (marie-test--with-text "mission m {\n  final: done;\n}\n"
    (comment-region (point-min) (point-max))
    (should (equal (buffer-string) "// mission m {\n//   final: done;\n// }\n"))
    (uncomment-region (point-min) (point-max))
    (should (equal (buffer-string) "mission m {\n  final: done;\n}\n"))))

(defun marie-test--compilation-messages (output)
  "The (FILE LINE COLUMN TYPE) of each message that `compile' finds in OUTPUT."
  (with-temp-buffer
    (insert "marie check\n" output)
    (let ((compilation-error-regexp-alist '(marie)))
      (compilation-mode)
      (font-lock-ensure)
      (compilation--ensure-parse (point-max))
      (let (found)
        (goto-char (point-min))
        (while (not (eobp))
          (let ((message (get-text-property (point) 'compilation-message)))
            (when message
              (let ((loc (compilation--message->loc message)))
                (push (list (car (compilation--file-struct->file-spec
                                  (compilation--loc->file-struct loc)))
                            (compilation--loc->line loc)
                            (compilation--loc->col loc)
                            (compilation--message->type message))
                      found))))
          (forward-line 1))
        (nreverse found)))))

(ert-deftest marie-mode-test-check-errors ()
  "The output of `marie check' becomes errors, warnings and notes of `compile'."
  (should (equal (marie-test--compilation-messages
                  (concat
                   "plans/hallway.plan:21:27: error: undeclared flag `batery_ok` [E0301]\n"
                   "   21 |     simple go() { initial: batery_ok; }\n"
                   "plans/hallway.plan:4:19: note: flags are declared here\n"
                   "help: did you mean `battery_ok`?\n"
                   "plans/hallway.plan:4:30: warning: flag `at_hall` is never used [W0701]\n"
                   "1 error, 1 warning\n"))
                 '(("plans/hallway.plan" 21 27 2)
                   ("plans/hallway.plan" 4 19 0)
                   ("plans/hallway.plan" 4 30 1)))))

(ert-deftest marie-mode-test-check-with-marie ()
  "The command of `marie-check' run with the real marie, its output read by `compile'.
The test suite sets MARIE_BINARY."
  (skip-unless (getenv "MARIE_BINARY"))
  (let* ((dir (make-temp-file "marie-check-" t))
         (file (expand-file-name "broken.plan" dir))
         (marie-executable (getenv "MARIE_BINARY")))
    (unwind-protect
        (progn
          (with-temp-file file
            (insert "flags { at_goal }\noperation drive();\n\nmission m {\n  final: at_goal;\n"
                    "  simple drive() { initial: batery_ok; turn_on: at_goal; }\n}\n"))
          (let ((output (with-temp-buffer
                          (call-process-shell-command (marie--check-command file) nil t)
                          (buffer-string))))
            (should (equal (marie-test--compilation-messages output)
                           (list (list file 6 29 2))))))
      (delete-directory dir t))))

(ert-deftest marie-mode-test-format-with-marie ()
  "`marie-format-buffer' gives what `marie fmt' prints, and keeps a broken buffer.
The test suite sets MARIE_BINARY."
  (skip-unless (getenv "MARIE_BINARY"))
  (let* ((marie-executable (getenv "MARIE_BINARY"))
         (sample (expand-file-name "hallway.plan" marie-test--samples))
         (expected (with-temp-buffer
                     (should (eq 0 (call-process marie-executable nil t nil "fmt" sample)))
                     (buffer-string)))
         (original (with-temp-buffer (insert-file-contents sample) (buffer-string))))
    (should-not (equal expected original))
    (marie-test--with-text original
      (marie-format-buffer)
      (should (equal (buffer-string) expected)))
    (marie-test--with-text "mission m {\n  final: done\n}\n"
      (should-error (marie-format-buffer) :type 'user-error)
      (should (equal (buffer-string) "mission m {\n  final: done\n}\n"))
      (with-current-buffer "*marie fmt*"
        (should (string-match-p ":2:[0-9]+: error: .*\\[E0101\\]" (buffer-string)))))))

(ert-deftest marie-mode-test-compile-command ()
  (marie-test--with-sample "hallway.plan"
    (should (string-match-p "\\`marie check .*hallway\\.plan\\'" compile-command))))

(provide 'marie-mode-test)

;;; marie-mode-test.el ends here
