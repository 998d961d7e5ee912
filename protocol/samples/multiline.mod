MODULE MultiLine
  PROC main()
    ! one statement over five lines, with a comment inside
    MoveAbsJ [[ 31.5, -12.25, 18.0,
                 -4.5, 62.75, 97.125 ], ! robot axes
              [ 9E9, 9E9, 9E9, 9E9, 9E9, 9E9 ]],
             v300,
             z20, tool0;
    ! a wait, then a move whose arguments each take a line
    WaitTime 0.5;
    MoveAbsJ [[-15,40,-20,10,35,-45],[9E9,9E9,9E9,9E9,9E9,9E9]],
      v300,
      fine,
      tool0;
  ENDPROC
ENDMODULE
