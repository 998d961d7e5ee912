MODULE StringsAndComments
  ! MoveAbsJ [[1,2,3,4,5,6],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;
  CONST string sHelp := "MoveAbsJ [[1,2,3,4,5,6],[9E9,9E9,9E9,9E9,9E9,9E9]] ""is"" ! not a comment";
  PROC main()
    TPWrite "next: MoveAbsJ [[7,8,9,10,11,12],[9E9]];";
    !MoveAbsJ [[10,20,30,40,50,60],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0;
    MoveAbsJ [[9.9715,19.9588,30.0239,39.8782,49.9321,60.0438],[9E9,9E9,9E9,9E9,9E9,9E9]], v100, fine, tool0; ! MoveAbsJ [[0,0,0,0,0,0],[9E9]]
    TPWrite "a ""quoted"" MoveAbsJ; and ! bang" \Num:=1;
  ENDPROC
ENDMODULE
